"""The documentation's commands run as written (docs/tutorials, howto, reference, explanation,
gymnasium.rst, interactions.rst, and the README's ```bash blocks).

Every ``.. code-block::`` of those pages is classified by the rst comment just above it
(invisible in the built pages):

- none: the block runs in the default suite (a ``console`` block's ``$`` commands in bash, a
  ``python`` block in a fresh interpreter), in order, in one folder per page;
- ``.. docs-test: slow``: it runs in the slow suite only (with the page's other blocks, in order);
- ``.. docs-test: file NAME``: its text is written to NAME in the page's folder (a module, a
  JSON file) before the blocks after it run;
- ``.. docs-test: skip: REASON``: never run (a serving app, an hour-long campaign); the reason
  is required.

In the default suite every command of every block, skipped or not, is also parsed by the
program's own parser, so a renamed or removed option fails at once; the slow suite runs every
block that is not skipped.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import textwrap
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(
    [p for d in ("tutorials", "howto", "reference", "explanation") for p in (DOCS / d).glob("*.rst")]
    + [DOCS / "gymnasium.rst", DOCS / "interactions.rst"]
)
MODES = ("run", "slow", "file", "skip")

_BLOCK = re.compile(
    r"(?:^\.\. docs-test: (?P<marker>[^\n]*)\n\n)?"
    r"^\.\. code-block:: (?P<language>\w+)\n(?:[ \t]+:[^\n]*\n)*\n(?P<body>(?:(?:[ \t]+[^\n]*)?\n)+)",
    flags=re.M,
)


@dataclass
class Block:
    page: str
    line: int
    language: str
    text: str
    mode: str  # run, slow, file or skip
    arg: str = ""  # the file name, or the reason for a skip

    def commands(self) -> list[str]:
        """The ``$`` commands of a console block, continuation lines joined."""
        out, current = [], None
        for line in self.text.splitlines():
            if current is not None:
                current += " " + line.strip()
            elif line.startswith("$ "):
                current = line[2:].strip()
            else:
                continue  # the output a console block shows
            if current.endswith("\\"):
                current = current[:-1].rstrip()
            else:
                out.append(current)
                current = None
        assert current is None, f"{self.page}:{self.line}: a command ends with a continuation"
        return out


def rst_blocks(path: Path) -> list[Block]:
    """The top-level code blocks of an rst page with their ``docs-test`` markers."""
    text = path.read_text(encoding="utf-8")
    blocks = []
    for m in _BLOCK.finditer(text):
        marker = (m.group("marker") or "run").strip()
        mode, _, arg = marker.partition(" ")
        if mode == "skip:":
            mode, arg = "skip", marker.split(":", 1)[1]
        line = text.count("\n", 0, m.start("language")) + 1
        blocks.append(
            Block(
                path.relative_to(ROOT).as_posix(),
                line,
                m.group("language"),
                textwrap.dedent(m.group("body")).rstrip() + "\n",
                mode,
                arg.strip(),
            )
        )
    return blocks


def readme_blocks() -> list[Block]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    out = []
    for m in re.finditer(r"^```(\w+)\n(.*?)^```", text, flags=re.S | re.M):
        language = {"bash": "console"}.get(m.group(1), m.group(1))
        body = m.group(2)
        if language == "console":
            body = "".join(f"$ {line}\n" for line in body.splitlines() if line.strip())
        out.append(Block("README.md", text.count("\n", 0, m.start()) + 1, language, body, "run"))
    return out


def _argv(command: str) -> list[list[str]]:
    """The argument vectors of a command line: ``&&`` chains split, leading ``VAR=value``
    assignments and trailing comments dropped."""
    out = []
    for part in re.split(r"\s&&\s", command):
        argv = shlex.split(part, comments=True)
        while argv and re.fullmatch(r"[A-Z_]+=\S*", argv[0]):
            argv = argv[1:]
        if argv:
            out.append(argv)
    return out


ALL = [b for p in PAGES for b in rst_blocks(p)]


def test_every_block_is_classified_and_has_something_to_run():
    assert len(PAGES) >= 20 and len(ALL) >= 30
    for b in ALL:
        where = f"{b.page}:{b.line}"
        assert b.mode in MODES, f"{where}: unknown docs-test marker {b.mode!r} (expected one of {MODES})"
        if b.mode == "skip":
            assert b.arg, f"{where}: a skipped block must say why"
        if b.mode == "file":
            assert re.fullmatch(r"[\w.-]+", b.arg), f"{where}: docs-test file needs a file name, got {b.arg!r}"
        if b.language == "console":
            assert b.commands(), f"{where}: a console block without a $ command"
        elif b.mode in ("run", "slow"):
            assert b.language == "python", f"{where}: a {b.language} block cannot run: mark it file or skip"
    # a marker that does not sit directly above a block would silently not apply
    for page in PAGES:
        markers = len(re.findall(r"^\.\. docs-test:", page.read_text(encoding="utf-8"), flags=re.M))
        placed = sum(1 for b in ALL if b.page == page.relative_to(ROOT).as_posix() and b.mode != "run")
        assert markers == placed, f"{page}: {markers - placed} docs-test marker(s) not directly above a code block"


def test_every_inquire_opt_command_in_the_docs_parses():
    """Every ``inquire-opt`` command of the docs and the README, run or skipped, is accepted
    by the program's parser (``--help`` would exit 0; a bad option exits 2)."""
    from inquire_opt.cli.parser import build_parser

    seen = 0
    for b in ALL + readme_blocks():
        for command in b.commands() if b.language == "console" else []:
            for argv in _argv(command):
                if argv[0] != "inquire-opt":
                    continue
                try:
                    build_parser().parse_args(argv[1:])
                except SystemExit as e:
                    pytest.fail(f"{b.page}:{b.line}: {' '.join(argv)} is refused by the parser (exit {e.code})")
                seen += 1
    assert seen >= 30


def _env(folder: Path) -> dict:
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    return {**os.environ, "PATH": path, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(folder)}


def _run_block(b: Block, folder: Path) -> None:
    where = f"{b.page}:{b.line}"
    if b.mode == "file":
        (folder / b.arg).write_text(b.text, encoding="utf-8")
        return
    if b.language == "python":
        runs = [[sys.executable, "-c", b.text]]
    else:
        runs = [["bash", "-euo", "pipefail", "-c", c] for c in b.commands()]
    for argv in runs:
        done = subprocess.run(argv, capture_output=True, text=True, cwd=str(folder), env=_env(folder), timeout=900)
        assert done.returncode == 0, f"{where}: {argv[-1][:300]}\nexit {done.returncode}\n{done.stderr[-3000:]}"
        outs = re.findall(r"--out (\S+)", argv[-1])
        for out in outs:
            assert (folder / out).is_dir(), f"{where}: {argv[-1][:200]} wrote no {out}"


def _page_folder(tmp_path: Path) -> Path:
    (tmp_path / "examples").symlink_to(ROOT / "examples")  # the gymnasium examples, as from the repository's root
    return tmp_path


DEFAULT_PAGES = sorted({b.page for b in ALL if b.mode == "run"})
SLOW_PAGES = sorted({b.page for b in ALL if b.mode in ("run", "slow")})


@pytest.mark.parametrize("page", DEFAULT_PAGES)
def test_the_pages_default_blocks_run(page, tmp_path):
    folder = _page_folder(tmp_path)
    for b in ALL:
        if b.page == page and b.mode in ("run", "file"):
            _run_block(b, folder)


@pytest.mark.slow
@pytest.mark.parametrize("page", SLOW_PAGES)
def test_every_block_of_the_page_runs(page, tmp_path):
    folder = _page_folder(tmp_path)
    for b in ALL:
        if b.page == page and b.mode != "skip":
            _run_block(b, folder)


def test_the_readme_commands_run(tmp_path):
    """The README's quick start (after its ``pip install .``) and its Python example."""
    folder = _page_folder(tmp_path)
    blocks = readme_blocks()
    quick = next(c for b in blocks if b.language == "console" for c in b.commands() if "inquire-opt run" in c)
    assert quick.startswith("pip install . && ")
    _run_block(Block("README.md", 0, "console", f"$ {quick.split('&& ', 1)[1]} --out runs/quick\n", "run"), folder)
    python = [b for b in blocks if b.language == "python"]
    assert len(python) == 1
    _run_block(python[0], folder)


def test_the_plugins_pyproject_snippet_declares_working_entry_points(tmp_path):
    """docs/howto/plugins.rst: the pyproject's entry points, installed (as a .dist-info next to
    the tutorial's mylab.py), make ``--domain reach`` and the new kind work by name alone."""
    page = DOCS / "howto" / "plugins.rst"
    blocks = rst_blocks(page)
    pyproject = tomllib.loads(next(b.text for b in blocks if b.language == "toml"))
    groups = pyproject["project"]["entry-points"]
    from inquire_opt.acquisition.base import ACQUISITIONS
    from inquire_opt.core.domain import DOMAINS
    from inquire_opt.core.interactions import INTERACTIONS
    from inquire_opt.core.teacher import TEACHERS
    from inquire_opt.learning.agents import AGENTS
    from inquire_opt.learning.beliefs import BELIEFS
    from inquire_opt.learning.weight_solvers import SOLVERS
    from inquire_opt.registry import Registry  # noqa: F401  (the groups below are the registries')

    known = {r.group for r in (ACQUISITIONS, DOMAINS, INTERACTIONS, TEACHERS, AGENTS, BELIEFS, SOLVERS)}
    assert set(groups) <= known
    for group in known:  # the page names every group
        assert f"``{group}``" in page.read_text(encoding="utf-8")

    module = next(b for b in rst_blocks(DOCS / "tutorials" / "own-domain.rst") if b.arg == "mylab.py")
    line = "register_interaction(BestOfThree())\n"
    assert module.text.endswith(line)  # the page says to delete it: the entry point registers the kind
    (tmp_path / "mylab.py").write_text(module.text[: -len(line)])
    dist = tmp_path / "mylab-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: mylab\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text(
        "".join(f"[{g}]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()) + "\n" for g, eps in groups.items())
    )
    (command,) = next(b for b in blocks if b.language == "console").commands()
    _run_block(Block(page.name, 0, "console", f"$ {command} --quiet --out runs/ep\n", "run"), tmp_path)
    records = (tmp_path / "runs" / "ep" / "records.csv").read_text()
    assert ",best-of-three," in records or "best-of-three" in (tmp_path / "runs" / "ep" / "config.json").read_text()
