"""An adversarial matrix of bad inputs, misbehaving plugins, interrupts, tampered folders and
numerics (issue 29's categories, on cases of its own, none of the issue's), each at tiny settings
in its own temporary folder.

A case is a command (``inquire-opt`` run in this process through ``inquire_opt.cli.main``) or an
API call, with the outcome it should have:

- ``refuse``: a :class:`~inquire_opt.errors.InquireError` (API) or exit status 2 with one
  ``inquire-opt: error:`` line and no traceback (CLI); for a folder, the folder left as it was;
- ``finish``: it ends normally, and where the case says so the result is checked (records of an
  interrupted-and-resumed run equal to an uninterrupted run's, byte for byte).

Anything else is not clean: an exception of another class, a traceback, a refusal of what should
run, a bad input that is accepted, a folder changed by a refused command, or a case that takes
more than 60 s (a hang).  Prints per category the cases tried and clean, then every unclean case.

    OPENBLAS_NUM_THREADS=1 python benchmarks/reliability_matrix.py [--out results/reliability/matrix.txt]
"""

from __future__ import annotations

import argparse
import contextlib
import io as _io
import shutil
import signal
import sys
import textwrap
import time
from pathlib import Path

import reliability_cases_inputs  # noqa: F401 - adds its cases
import reliability_cases_plugins  # noqa: F401 - adds its cases
from reliability_cases_plugins import MODULES, PLUGIN, PLUGIN_SOURCE
from reliability_harness import CASES, RESUMABLE, ROOT, TIMEOUT, TINY, Hang, _alarm

import inquire_opt.cli.commands as commands
from inquire_opt.cli import main


# --------------------------------------------------------------------------- the run
def setup() -> None:
    (ROOT / "plugins").mkdir()
    (ROOT / "plugins" / f"{PLUGIN}.py").write_text(textwrap.dedent(PLUGIN_SOURCE))
    for name, source in MODULES.items():
        (ROOT / "plugins" / f"{name}.py").write_text(source)
    sys.path.insert(0, str(ROOT / "plugins"))
    (ROOT / "list.json").write_text("[1, 2]")
    (ROOT / "binary.bin").write_bytes(b"\xff\xfe\x00{")
    (ROOT / "empty").mkdir()
    (ROOT / "foreign").mkdir()
    (ROOT / "foreign" / "mine.txt").write_text("a user's file")
    with contextlib.redirect_stdout(_io.StringIO()), contextlib.redirect_stderr(_io.StringIO()):
        assert main(["run", *TINY, "--agent", "inquire", "--out", str(ROOT / "made")]) == 0
    real, count = commands.run_unit, [0]

    def flaky(*args, **kwargs):
        count[0] += 1
        if count[0] > 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    commands.run_unit = flaky
    try:
        with contextlib.redirect_stdout(_io.StringIO()), contextlib.redirect_stderr(_io.StringIO()):
            main(
                [
                    "run",
                    *RESUMABLE,
                    "--agent",
                    "inquire",
                    "--agent",
                    "preferences-only",
                    "--out",
                    str(ROOT / "interrupted"),
                ]
            )
    finally:
        commands.run_unit = real
    with contextlib.redirect_stdout(_io.StringIO()), contextlib.redirect_stderr(_io.StringIO()):
        assert (
            main(
                [
                    "run",
                    *RESUMABLE,
                    "--agent",
                    "inquire",
                    "--agent",
                    "preferences-only",
                    "--out",
                    str(ROOT / "uninterrupted"),
                ]
            )
            == 0
        )


def run(selected: str | None = None) -> list[tuple[str, str, bool, str, float]]:
    setup()
    signal.signal(signal.SIGALRM, _alarm)
    results = []
    for k, (category, name, check) in enumerate(CASES):
        if selected and selected not in f"{category}: {name}":
            continue
        tmp = ROOT / f"case{k:03d}"
        tmp.mkdir()
        t0 = time.perf_counter()
        signal.alarm(TIMEOUT)
        try:
            ok, detail = check(tmp)
        except Hang as exc:
            ok, detail = False, f"hang: {exc}"
        except BaseException as exc:  # noqa: BLE001 - the matrix itself must not stop
            ok, detail = False, f"raw {type(exc).__name__}: {str(exc)[:160]}"
        finally:
            signal.alarm(0)
        results.append((category, name, bool(ok), detail, time.perf_counter() - t0))
        print(
            f"{'clean' if ok else 'NOT CLEAN':>9}  {category}: {name}  ({time.perf_counter() - t0:.1f} s)",
            file=sys.stderr,
            flush=True,
        )
    return results


def table(results) -> str:
    lines = [
        "# The fresh reliability matrix (benchmarks/reliability_matrix.py)",
        "",
        f"{len(results)} cases, tiny settings, each in its own temporary folder; "
        f"run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
        "",
        "| category | tried | clean |",
        "|---|---:|---:|",
    ]
    categories = list(dict.fromkeys(r[0] for r in results))
    for c in categories:
        rows = [r for r in results if r[0] == c]
        lines.append(f"| {c} | {len(rows)} | {sum(r[2] for r in rows)} |")
    total, clean = len(results), sum(r[2] for r in results)
    lines.append(f"| **all** | **{total}** | **{clean} ({100 * clean / max(total, 1):.1f} %)** |")
    bad = [r for r in results if not r[2]]
    lines += ["", "## Not clean" if bad else "## Not clean: none", ""]
    lines += [f"- {c}: {n}: {d}" for c, n, _, d, _ in bad]
    lines += ["", "## Every case", ""]
    lines += [f"- [{'clean' if ok else 'NOT CLEAN'}] {c}: {n} ({s:.1f} s): {d}" for c, n, ok, d, s in results]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="also write the table here")
    parser.add_argument("--only", default=None, help="run the cases whose 'category: name' contains this")
    parser.add_argument(
        "--memory",
        type=float,
        default=6.0,
        help="address-space limit in GB (a case that would fill the memory fails with MemoryError instead)",
    )
    args = parser.parse_args()
    import resource

    limit = int(args.memory * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    try:
        results = run(args.only)
        text = table(results)
        print(text)
        if args.out:
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            Path(args.out).write_text(text)
    finally:
        shutil.rmtree(ROOT, ignore_errors=True)
