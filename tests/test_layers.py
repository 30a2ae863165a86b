"""The import contract: which module may import which, no import circles, short modules.

Read :data:`LAYERS` for the architecture.  Every ``.py`` file of ``inquire_opt/``,
``domains/`` and ``solvers/`` is parsed with :mod:`ast` under its installed module
name (``domains/lds.py`` is ``inquire_opt.domains.lds``, from the package-dir mapping
in pyproject.toml); nothing is imported.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The architecture, bottom to top.  A row: layer name; level (its height: layers of
#: one level are siblings that must not import each other); the modules it holds
#: (``"pkg.*"``: the package and everything in it; otherwise exactly that module); and
#: the rule, what its modules may import: layer names (the row's own name when its
#: modules may import each other), or single modules of another layer.  Function-local
#: imports count too.  The core reaches the plugins (domains/, solvers/) only through
#: registry strings ("module:attr"), which are not imports.
LAYERS: list[tuple[str, int, tuple[str, ...], tuple[str, ...]]] = [
    # name         level  modules                                   may import
    ("errors", 0, ("inquire_opt.errors",), ()),
    (
        "leaves",
        1,
        (
            "inquire_opt.registry",
            "inquire_opt._arrays",
            "inquire_opt._io",
            "inquire_opt._validate",
            "inquire_opt._deprecated",
            "inquire_opt.paper",
        ),
        ("errors",),
    ),  # not each other
    ("core", 2, ("inquire_opt.core.*",), ("errors", "leaves", "core")),
    ("acquisition", 3, ("inquire_opt.acquisition.*",), ("errors", "leaves", "core", "acquisition")),
    ("learning", 4, ("inquire_opt.learning.*",), ("errors", "leaves", "core", "acquisition", "learning")),
    ("teachers", 4, ("inquire_opt.teachers.*",), ("errors", "leaves", "core", "acquisition", "teachers")),
    # plugins: domains and weight solvers / belief samplers
    (
        "solvers",
        5,
        ("inquire_opt.solvers.*",),
        ("errors", "leaves", "core", "solvers", "inquire_opt.learning.weight_solvers", "inquire_opt.learning.beliefs"),
    ),
    (
        "domains",
        5,
        ("inquire_opt.domains.*",),
        ("errors", "leaves", "core", "domains", "inquire_opt.solvers.trajectory"),
    ),
    (
        "running",
        6,
        ("inquire_opt.running.*",),
        ("errors", "leaves", "core", "acquisition", "learning", "teachers", "running"),
    ),
    (
        "reporting",
        7,
        ("inquire_opt.reporting.*",),
        ("errors", "leaves", "core", "acquisition", "learning", "teachers", "running", "reporting"),
    ),
    (
        "testing",
        7,
        ("inquire_opt.testing.*",),
        ("errors", "leaves", "core", "acquisition", "learning", "teachers", "running", "testing"),
    ),
    (
        "teach",
        8,
        ("inquire_opt.teach.*",),
        ("errors", "leaves", "core", "acquisition", "learning", "teachers", "running", "reporting", "domains", "teach"),
    ),
    ("top", 8, ("inquire_opt", "inquire_opt.cli", "inquire_opt.cli.*"), ("*",)),
]

MAX_LINES = 400
#: optional heavy backends that ``import inquire_opt`` must not load
HEAVY = ("casadi", "cvxpy", "gymnasium", "Box2D", "ray", "matplotlib", "PIL")
ROOT_PACKAGE = "inquire_opt"


# ---------------------------------------------------------------------------- the checker


@dataclass(frozen=True)
class Module:
    name: str  # installed dotted name
    source: str
    is_package: bool = False  # an __init__.py
    path: str = ""

    def __repr__(self) -> str:
        return f"Module({self.name!r})"


@dataclass(frozen=True)
class Import:
    target: str  # dotted module name (or a missing one, for the report)
    line: int
    module_level: bool  # executed on import (not inside a def)
    type_checking: bool  # under ``if TYPE_CHECKING:``


def _layer_of(name: str) -> str | None:
    best, best_len = None, -1
    for layer, _, patterns, _ in LAYERS:
        for p in patterns:
            if p.endswith(".*"):
                pkg = p[:-2]
                hit = name == pkg or name.startswith(pkg + ".")
                size = len(pkg)
            else:
                hit, size = name == p, len(p)
            if hit and size > best_len:
                best, best_len = layer, size
    return best


_LEVEL = {layer: level for layer, level, _, _ in LAYERS}
_ALLOWED = {layer: allowed for layer, _, _, allowed in LAYERS}


def _is_ours(name: str) -> bool:
    return name == ROOT_PACKAGE or name.startswith(ROOT_PACKAGE + ".")


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def parse_imports(module: Module, known: set[str]) -> list[Import]:
    """Every import of one of our modules in ``module``: absolute or relative, at module
    level, in a class body, under ``if TYPE_CHECKING:`` or inside a function."""
    tree = ast.parse(module.source, filename=module.path or module.name)
    package = module.name if module.is_package else module.name.rpartition(".")[0]
    found: list[Import] = []

    def add(target: str, node: ast.stmt, in_def: bool, in_tc: bool) -> None:
        if _is_ours(target):
            found.append(Import(target, node.lineno, not in_def, in_tc))

    def visit(nodes, in_def: bool, in_tc: bool) -> None:
        for node in nodes:
            if isinstance(node, ast.Import):
                for alias in node.names:
                    add(alias.name, node, in_def, in_tc)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = package.split(".")
                    base = ".".join(parts[: len(parts) - (node.level - 1)])
                    source = f"{base}.{node.module}" if node.module else base
                else:
                    source = node.module or ""
                # ``from pkg import mod`` imports the submodule; ``from mod import name`` the module
                targets = {f"{source}.{a.name}" if f"{source}.{a.name}" in known else source for a in node.names}
                for target in sorted(targets):
                    add(target, node, in_def, in_tc)
            elif isinstance(node, ast.If) and _is_type_checking(node.test):
                visit(node.body, in_def, True)
                visit(node.orelse, in_def, in_tc)
            else:
                inner_def = in_def or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
                visit(ast.iter_child_nodes(node), inner_def, in_tc)

    visit(tree.body, False, False)
    return found


def _import_map(modules: list[Module]) -> dict[str, list[Import]]:
    known = {m.name for m in modules}
    return {m.name: parse_imports(m, known) for m in modules}


def layer_violations(modules: list[Module]) -> list[str]:
    """``"module -> imported (why)"`` for every import that breaks :data:`LAYERS`."""
    known = {m.name for m in modules}
    out = []
    for name, imports in _import_map(modules).items():
        own = _layer_of(name)
        if own is None:
            out.append(f"{name} is in no layer: add it to LAYERS in tests/test_layers.py")
            continue
        allowed = _ALLOWED[own]
        for imp in imports:
            where = f"{name}:{imp.line}"
            if imp.target not in known:
                out.append(f"{where} -> {imp.target} (no such module)")
                continue
            other = _layer_of(imp.target)
            if other is None or "*" in allowed or imp.target == name:
                continue  # a module in no layer is reported on its own
            if other in allowed or any(imp.target == a or imp.target.startswith(a + ".") for a in allowed if "." in a):
                continue
            if _LEVEL[other] > _LEVEL[own]:
                why = f"layer {other} above layer {own}"
            elif other == own:
                why = f"layer {own} modules must not import each other"
            else:
                why = f"layer {other} is not importable from layer {own}"
            out.append(f"{where} -> {imp.target} ({why})")
    return sorted(set(out))


def import_cycles(modules: list[Module]) -> list[list[str]]:
    """The strongly connected components (circles) of the module-level import graph
    (imports inside functions and under ``if TYPE_CHECKING:`` do not count)."""
    known = {m.name for m in modules}
    graph = {
        name: sorted({i.target for i in imports if i.module_level and not i.type_checking and i.target in known})
        for name, imports in _import_map(modules).items()
    }
    # Tarjan's algorithm, iterative
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(graph[start]))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, edges = work[-1]
            advanced = False
            for nxt in edges:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(graph[nxt])))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    comp.append(member)
                    if member == node:
                        break
                if len(comp) > 1 or node in graph[node]:
                    components.append(sorted(comp))
    return sorted(components)


def long_modules(modules: list[Module], limit: int = MAX_LINES) -> list[str]:
    return sorted(f"{m.path or m.name}: {n} lines" for m in modules if (n := len(m.source.splitlines())) > limit)


def repository_modules(root: Path = ROOT) -> list[Module]:
    """Every .py file of the installed packages, named as installed (package-dir of pyproject)."""
    config = tomllib.loads((root / "pyproject.toml").read_text())
    package_dir: dict[str, str] = config["tool"]["setuptools"]["package-dir"]
    modules: dict[str, Module] = {}
    for package, folder in package_dir.items():
        base = root / folder
        for path in sorted(base.rglob("*.py")):
            rel = path.relative_to(base)
            if "__pycache__" in rel.parts:
                continue
            parts = [package, *rel.with_suffix("").parts]
            is_package = parts[-1] == "__init__"
            if is_package:
                parts.pop()
            name = ".".join(parts)
            # a mapped sub-package (inquire_opt.domains = "domains") wins over a same-named folder
            if name in modules and len(package) < len(modules[name].name):
                continue
            modules[name] = Module(name, path.read_text(), is_package, str(path.relative_to(root)))
    return sorted(modules.values(), key=lambda m: m.name)


# ---------------------------------------------------------------------------- the contract


@pytest.fixture(scope="module")
def modules() -> list[Module]:
    found = repository_modules()
    names = {m.name for m in found}
    assert {"inquire_opt", "inquire_opt.core.domain", "inquire_opt.domains.lds", "inquire_opt.solvers.ipopt"} <= names
    return found


def test_every_import_goes_to_the_same_or_a_lower_layer(modules):
    violations = layer_violations(modules)
    assert not violations, "imports against the layers (see LAYERS in tests/test_layers.py):\n  " + "\n  ".join(
        violations
    )


def test_no_import_circles_at_module_level(modules):
    cycles = import_cycles(modules)
    assert not cycles, "import circles (module-level imports):\n  " + "\n  ".join(" <-> ".join(c) for c in cycles)


def test_no_module_over_400_lines(modules):
    long = long_modules(modules)
    assert not long, f"modules over {MAX_LINES} lines (split them):\n  " + "\n  ".join(long)


def test_import_inquire_opt_loads_no_heavy_backend():
    # a clean interpreter in the repository root, so it imports this checkout
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["OPENBLAS_NUM_THREADS"] = "1"
    code = (
        "import sys, inquire_opt\n"
        f"heavy = {HEAVY!r}\n"
        "print(inquire_opt.__file__)\n"
        "print(' '.join(sorted({m.split('.')[0] for m in sys.modules} & set(heavy))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    where, loaded = (out.stdout.splitlines() + ["", ""])[:2]
    assert Path(where).resolve().is_relative_to(ROOT / "inquire_opt"), where
    assert not loaded.split(), f"import inquire_opt loads {loaded}"


# ---------------------------------------------------------------------------- the checker can fail


def _synthetic() -> list[Module]:
    return [
        Module("inquire_opt", "from inquire_opt.running import run\n", True),
        Module("inquire_opt.errors", ""),
        Module("inquire_opt._validate", "from inquire_opt import errors\nfrom inquire_opt import paper\n"),
        Module("inquire_opt.paper", ""),
        Module("inquire_opt.core", "", True),
        Module(
            "inquire_opt.core.a",
            "from typing import TYPE_CHECKING\n"
            "from . import b\n"
            "if TYPE_CHECKING:\n    from inquire_opt.core.c import C\n"
            "def f():\n    from ..running import run\n    import inquire_opt.nowhere\n",
        ),
        Module("inquire_opt.core.b", "class B:\n    from inquire_opt.core.a import f\n"),  # a <-> b at import
        Module("inquire_opt.core.c", "from inquire_opt.core.a import f\n"),  # c -> a; a -> c only for typing
        Module("inquire_opt.learning", "", True),
        Module("inquire_opt.learning.agents", "from inquire_opt.teachers.oracle import O\n"),
        Module("inquire_opt.learning.weight_solvers", "from inquire_opt.core import a\n"),
        Module("inquire_opt.teachers", "", True),
        Module("inquire_opt.teachers.oracle", "from inquire_opt.core.a import f\n"),
        Module("inquire_opt.running", "", True),
        Module("inquire_opt.running.run", "def main():\n    from inquire_opt.domains import lds\n"),
        Module("inquire_opt.domains", "", True),
        Module(
            "inquire_opt.domains.lds",
            "from inquire_opt.solvers.trajectory import x\nfrom inquire_opt.solvers import ipopt\n" + "\n" * 400,
        ),
        Module("inquire_opt.solvers", "", True),
        Module("inquire_opt.solvers.trajectory", "from inquire_opt.core.types import T\n"),
        Module(
            "inquire_opt.solvers.ipopt",
            "from .trajectory import x\nfrom inquire_opt.learning.weight_solvers import W\n",
        ),
        Module("inquire_opt.extra", ""),
    ]


def test_checker_reports_each_kind_of_violation():
    mods = _synthetic()
    assert layer_violations(mods) == sorted(
        [
            "inquire_opt._validate:2 -> inquire_opt.paper (layer leaves modules must not import each other)",
            "inquire_opt.core.a:6 -> inquire_opt.running.run (layer running above layer core)",
            "inquire_opt.core.a:7 -> inquire_opt.nowhere (no such module)",
            "inquire_opt.domains.lds:2 -> inquire_opt.solvers.ipopt (layer solvers is not importable from layer domains)",
            "inquire_opt.extra is in no layer: add it to LAYERS in tests/test_layers.py",
            "inquire_opt.learning.agents:1 -> inquire_opt.teachers.oracle (layer teachers is not importable from layer learning)",
            "inquire_opt.running.run:2 -> inquire_opt.domains.lds (layer domains is not importable from layer running)",
            "inquire_opt.solvers.trajectory:1 -> inquire_opt.core.types (no such module)",
        ]
    )
    # the typing-only import a -> c and the function-local a -> running make no circle
    assert import_cycles(mods) == [["inquire_opt.core.a", "inquire_opt.core.b"]]
    assert long_modules(mods) == ["inquire_opt.domains.lds: 402 lines"]


def test_checker_finds_longer_circles_and_self_imports():
    mods = [
        Module("inquire_opt.x", "import inquire_opt.y\n"),
        Module("inquire_opt.y", "from inquire_opt import z\n"),
        Module("inquire_opt.z", "try:\n    from inquire_opt.x import X\nexcept ImportError:\n    pass\n"),
        Module("inquire_opt.s", "import inquire_opt.s\n"),
        Module("inquire_opt.t", "import inquire_opt.x\n"),
    ]
    assert import_cycles(mods) == [["inquire_opt.s"], ["inquire_opt.x", "inquire_opt.y", "inquire_opt.z"]]


def test_installed_names_follow_the_package_dir_mapping(modules):
    by_name = {m.name: m.path for m in modules}
    assert by_name["inquire_opt.domains.lds"] == os.path.join("domains", "lds.py")
    assert by_name["inquire_opt.solvers"] == os.path.join("solvers", "__init__.py")
    assert by_name["inquire_opt.core.domain"] == os.path.join("inquire_opt", "core", "domain.py")
