"""The type checker's contract: the problem model, acquisition and learning pass mypy's strict mode.

``[tool.mypy]`` in pyproject.toml spells out the flags of ``mypy --strict`` for the modules of
:data:`STRICT_PACKAGES` (``strict = true`` in an override section would switch them on for
every module), and ``mypy`` run over those modules reports no error.  The rest of the
package is checked by mypy's default rules (``mypy`` without arguments, from the repository).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "pyproject.toml"

#: the packages checked strictly
STRICT_PACKAGES = ("inquire_opt.core", "inquire_opt.acquisition", "inquire_opt.learning")
#: modules of those packages not annotated yet (issue 30, item 4): checked by the default rules only
PENDING: set[str] = set()  # modules of the strict packages not annotated yet (none)

needs_mypy = pytest.mark.skipif(
    importlib.util.find_spec("mypy") is None,
    reason="mypy is not installed (it is in the test extra: pip install -e '.[test]')",
)


def _mypy_config() -> dict:
    return tomllib.loads(CONFIG.read_text(encoding="utf-8"))["tool"]["mypy"]


def _strict_override() -> dict:
    wanted = {f"{p}.*" for p in STRICT_PACKAGES}
    found = [o for o in _mypy_config().get("overrides", []) if wanted <= set(o.get("module", ()))]
    assert len(found) == 1, f"one [[tool.mypy.overrides]] section names {sorted(wanted)}, found {len(found)}"
    return found[0]


def _strict_modules() -> list[Path]:
    files = []
    for package in STRICT_PACKAGES:
        for path in sorted((ROOT / package.replace(".", "/")).rglob("*.py")):
            module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
            if module not in PENDING:
                files.append(path)
    return files


@needs_mypy
def test_the_strict_packages_get_every_flag_of_mypy_strict():
    from mypy.main import define_options
    from mypy.options import PER_MODULE_OPTIONS

    _, _, assignments = define_options()  # (option, value) pairs that --strict sets
    config, override = _mypy_config(), _strict_override()
    assert "strict" not in override, "strict = true in an override section turns strict mode on for every module"
    assert "strict" not in config, "strict mode is for the strict packages, not the whole package"
    wrong = {}
    for option, value in assignments:
        section = override if option in PER_MODULE_OPTIONS else config  # a few are global only
        if section.get(option) is not value:
            wrong[option] = section.get(option)
    assert not wrong, f"flags of mypy --strict missing or different (option: configured value): {wrong}"


def test_the_pending_modules_exist():
    missing = [m for m in PENDING if not (ROOT / (m.replace(".", "/") + ".py")).is_file()]
    assert not missing, f"PENDING names modules that do not exist (renamed? drop them): {missing}"


@needs_mypy
@pytest.mark.slow  # 25 s of CPU without mypy's cache (.mypy_cache), 5 s with it
def test_the_strict_packages_pass_mypy():
    files = _strict_modules()
    assert len(files) > 20, f"found only {len(files)} modules in {STRICT_PACKAGES}"
    # imported modules outside the list (the rest of the package) are followed for their types
    # but their own errors are not reported here
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--config-file",
            str(CONFIG),
            "--follow-imports=silent",
            "--no-error-summary",
            *(str(f.relative_to(ROOT)) for f in files),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert result.returncode == 0, f"mypy --strict on {STRICT_PACKAGES}:\n{result.stdout}{result.stderr}"
