"""The wheel: what it holds, and that it works installed on its own.

One wheel is built (from a copy of the sources, so the checkout gets no ``build/``)
and installed into a fresh venv that sees the site-packages of the environment the
tests run in (numpy, CasADi, ...: whatever that environment is, the system's Python, a
virtualenv or a conda env) but takes inquire_opt from the wheel, in a working directory
holding decoy ``domains/`` and ``solvers/`` folders that raise if they are imported.

The fresh venv is not built with ``system_site_packages=True``: from a virtualenv's
Python that gives the *base* interpreter's packages, not the virtualenv's, and the test
failed in every virtualenv (``ModuleNotFoundError: matplotlib``).  Instead a ``.pth`` file
in the fresh venv lists the site directories of the running interpreter.  Paths that a
``.pth`` file adds are not scanned for ``.pth`` files of their own, so the checkout's
editable install (a ``.pth`` finder) stays invisible there.  The wheel goes in without
pip's dependency resolution (the running environment holds an editable inquire-opt of
the same version, which would count as installed), and a check in the fresh venv then
finds every dependency the wheel declares, at a version it allows.

A second, slow test installs the wheel *and its declared dependencies* from the package
index pip is configured with into a venv that sees nothing else; it skips, saying why,
when the index cannot be reached.  None of this needs root: it writes only below the
test's temporary folders.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import textwrap
import tomllib
import venv
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PACKAGE_DIR: dict[str, str] = PYPROJECT["tool"]["setuptools"]["package-dir"]


def _clean_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["OPENBLAS_NUM_THREADS"] = "1"
    return env


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, env=_clean_env(), timeout=600, **kw)


def _setuptools_version() -> tuple[int, ...]:
    try:
        return tuple(int(p) for p in metadata.version("setuptools").split(".")[:2])
    except (metadata.PackageNotFoundError, ValueError):
        return (0,)


def _source_copy(dest: Path) -> Path:
    """The files the build reads, copied to ``dest``."""
    for name in ("pyproject.toml", "README.md", *PYPROJECT["project"].get("license-files", [])):
        shutil.copy2(ROOT / name, dest / name)
    for folder in sorted(set(PACKAGE_DIR.values())):
        shutil.copytree(ROOT / folder, dest / folder, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = _source_copy(tmp_path_factory.mktemp("src"))
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-w", str(out)]
    # pyproject asks for setuptools >= 77: use the installed one if it is that new,
    # else let pip's build isolation get it from the package index
    isolated = _setuptools_version() < (77,)
    if not isolated:
        cmd.append("--no-build-isolation")
    done = _run(cmd, cwd=src)
    if done.returncode != 0:
        log = done.stdout + done.stderr
        if "No module named pip" in log or (isolated and "satisfies the requirement setuptools" in log):
            pytest.skip(f"pip wheel is unavailable here: {log.strip().splitlines()[-1]}")
        pytest.fail(f"pip wheel failed:\n{log[-4000:]}")
    (built,) = out.glob("inquire_opt-*.whl")
    return built


def _installed_paths() -> set[str]:
    """Where each source file lands in the wheel, from pyproject's package-dir."""
    paths = set()
    for package, folder in PACKAGE_DIR.items():
        for path in (ROOT / folder).rglob("*.py"):
            rel = path.relative_to(ROOT / folder)
            if "__pycache__" not in rel.parts:
                paths.add("/".join([*package.split("."), *rel.parts]))
    return paths


def test_wheel_holds_only_the_inquire_opt_package_and_its_metadata(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    dist_info = next(n.split("/")[0] for n in names if n.split("/")[0].endswith(".dist-info"))
    stray = [n for n in names if not (n.startswith("inquire_opt/") or n.startswith(dist_info + "/"))]
    assert not stray, f"files outside inquire_opt/ in the wheel: {stray}"
    assert not [n for n in names if n.startswith(("domains/", "solvers/"))]
    assert {"inquire_opt/__init__.py", "inquire_opt/domains/lds.py", "inquire_opt/solvers/ipopt.py"} <= set(names)
    missing = sorted(_installed_paths() - set(names))
    assert not missing, f"source files missing from the wheel (a package not listed in pyproject?): {missing}"
    licenses = [n for n in names if n.startswith(dist_info + "/") and n.rsplit("/", 1)[-1] == "LICENSE"]
    assert licenses, f"no LICENSE in {dist_info}: {[n for n in names if n.startswith(dist_info)]}"
    with zipfile.ZipFile(wheel) as z:
        assert "Copyright (c) 2026 The inquire-opt developers" in z.read(licenses[0]).decode()
        meta = z.read(f"{dist_info}/METADATA").decode()
        entry_points = z.read(f"{dist_info}/entry_points.txt").decode()
    assert "License-Expression: MIT" in meta or "License: MIT" in meta
    assert "inquire-opt = inquire_opt.cli:console_main" in entry_points


_DECOY = 'raise RuntimeError("the decoy {name} in the working directory was imported instead of the wheel")\n'

_CHECK = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    import inquire_opt
    from inquire_opt import make_domain, make_solver

    domain = make_domain("lds")
    rng = np.random.default_rng(0)
    trajectories = domain.sample_trajectories(domain.random_state(rng), 3, rng)
    solver = make_solver("ipopt")
    import inquire_opt.domains.lds, inquire_opt.solvers.ipopt
    print(json.dumps({
        "package": inquire_opt.__file__,
        "lds": inquire_opt.domains.lds.__file__,
        "ipopt": inquire_opt.solvers.ipopt.__file__,
        "n": len(trajectories),
        "finite": bool(np.isfinite(trajectories.phi).all()),
        "solver": solver.name,
        "top_level": sorted(m for m in ("domains", "solvers") if m in sys.modules),
        "prefix": sys.prefix,
    }))
    """
)


def _site_directories() -> list[str]:
    """The running interpreter's site directories (its venv's, a conda env's or the
    system's, and the user site), never the checkout's sources: only site-packages and
    dist-packages folders, which may lie inside the checkout (a ``.venv`` made there, as
    many users make it)."""
    dirs = [*site.getsitepackages(), *([site.getusersitepackages()] if site.ENABLE_USER_SITE else [])]
    dirs += [p for p in sys.path if p.endswith(("site-packages", "dist-packages"))]
    out: list[str] = []
    for d in dirs:
        path = Path(d).resolve()
        if path.is_dir() and path.name in ("site-packages", "dist-packages") and str(path) not in out:
            out.append(str(path))
    return out


def _fresh_venv(env_dir: Path) -> Path:
    """A venv at ``env_dir`` whose Python sees the running environment's packages; its python."""
    venv.EnvBuilder(system_site_packages=False, with_pip=False, symlinks=os.name != "nt").create(env_dir)
    python = env_dir / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    purelib = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
    assert purelib.returncode == 0, purelib.stderr
    Path(purelib.stdout.strip(), "outer-environment.pth").write_text("\n".join(_site_directories()) + "\n")
    return python


def test_the_fresh_venv_sees_the_test_environment_and_not_the_checkout(tmp_path):
    python = _fresh_venv(tmp_path / "venv")
    done = _run(
        [str(python), "-c", "import matplotlib, numpy, sys; print(numpy.__file__); print(sys.prefix)"], cwd=tmp_path
    )
    assert done.returncode == 0, done.stdout + done.stderr
    numpy_file, prefix = done.stdout.strip().splitlines()[-2:]
    import numpy

    assert Path(numpy_file).resolve() == Path(numpy.__file__).resolve()
    assert Path(prefix).resolve() == (tmp_path / "venv").resolve()
    done = _run([str(python), "-c", "import inquire_opt"], cwd=tmp_path)
    assert done.returncode != 0 and "No module named 'inquire_opt'" in done.stderr, (
        "the checkout's editable install leaked into the fresh venv"
    )


def test_wheel_installs_and_runs_in_a_fresh_venv(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    try:
        python = _fresh_venv(env_dir)
    except Exception as exc:  # noqa: BLE001 - any failure means no venv here
        pytest.skip(f"venv is unavailable here: {exc}")
    # the running environment's pip, run by the venv's python, installs into the venv;
    # --ignore-installed because that environment already has inquire-opt (the editable checkout)
    done = _run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--ignore-installed", str(wheel)])
    if "No module named pip" in done.stderr:
        pytest.skip("no pip in the environment the tests run in")
    assert done.returncode == 0, done.stdout + done.stderr

    work = tmp_path / "work"
    for folder, module in (("domains", "lds"), ("solvers", "ipopt")):
        (work / folder).mkdir(parents=True)
        (work / folder / "__init__.py").write_text("")
        (work / folder / f"{module}.py").write_text(_DECOY.format(name=f"{folder}/{module}.py"))
    done = _run([str(python), "-c", _CHECK], cwd=work)
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    _check_report(report, env_dir)
    deps = _run([str(python), "-c", _DEPENDENCIES, str(wheel)], cwd=work)
    assert deps.returncode == 0, deps.stdout + deps.stderr
    assert json.loads(deps.stdout.strip().splitlines()[-1]) == {"unmet": []}
    # the wheel's console script, as a user runs it
    script = env_dir / ("Scripts/inquire-opt.exe" if os.name == "nt" else "bin/inquire-opt")
    done = _run(
        [
            str(script),
            "run",
            "--agent",
            "inquire",
            "-N",
            "8",
            "-M",
            "4",
            "--queries",
            "1",
            "--runs",
            "1",
            "--tests",
            "2",
            "--quiet",
            "--out",
            "cli-run",
        ],
        cwd=work,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert (work / "cli-run" / "records.csv").read_text().count("\n") == 1 + 2


#: in the fresh venv: every requirement the wheel's METADATA declares (no extra's) that no installed
#: distribution satisfies, as JSON
_DEPENDENCIES = textwrap.dedent(
    """
    import json, sys, zipfile
    from importlib import metadata
    from packaging.requirements import Requirement

    with zipfile.ZipFile(sys.argv[1]) as z:
        name = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        meta = z.read(name).decode()
    unmet = []
    for line in meta.splitlines():
        if not line.startswith("Requires-Dist:"):
            continue
        req = Requirement(line.split(":", 1)[1].strip())
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue  # an extra's requirement
        try:
            version = metadata.version(req.name)
        except metadata.PackageNotFoundError:
            unmet.append(f"{req} (not installed)")
            continue
        if not req.specifier.contains(version, prereleases=True):
            unmet.append(f"{req} (found {version})")
    print(json.dumps({"unmet": unmet}))
    """
)


def _check_report(report: dict, env_dir: Path) -> None:
    """What :data:`_CHECK` printed says the wheel, not the checkout, was imported from ``env_dir``."""
    venv_root = env_dir.resolve()
    for key in ("package", "lds", "ipopt"):
        where = Path(report[key]).resolve()
        assert where.is_relative_to(venv_root), f"{key} came from {where}, not the venv {venv_root}"
        assert not where.is_relative_to(ROOT), f"{key} came from the checkout: {where}"
    package = Path(report["package"]).resolve().parent
    assert Path(report["lds"]).resolve() == package / "domains" / "lds.py"
    assert Path(report["ipopt"]).resolve() == package / "solvers" / "ipopt.py"
    assert report["n"] == 3 and report["finite"] and report["solver"] == "ipopt"
    assert report["top_level"] == [], "something imported a top-level domains/solvers package"
    assert Path(report["prefix"]).resolve() == venv_root


#: what pip prints when it cannot reach a package index (no network, a proxy, no DNS)
_UNREACHABLE = (
    "Failed to establish a new connection",
    "Temporary failure in name resolution",
    "Could not fetch URL",
    "NewConnectionError",
    "ConnectTimeoutError",
    "Network is unreachable",
    "ProxyError",
    "connection broken",
    "Read timed out",
)


@pytest.mark.slow
def test_wheel_and_its_declared_dependencies_install_into_an_isolated_venv(wheel, tmp_path):
    """The wheel and what it declares, from the package index pip is configured with, into a venv that
    sees no other environment (no ``.pth``): the declared dependencies are enough to run it.  Skips,
    saying why, when the index cannot be reached."""
    env_dir = tmp_path / "isolated"
    try:
        venv.EnvBuilder(system_site_packages=False, with_pip=False, symlinks=os.name != "nt").create(env_dir)
    except Exception as exc:  # noqa: BLE001 - any failure means no venv here
        pytest.skip(f"venv is unavailable here: {exc}")
    python = env_dir / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    # the running environment's pip installs into the venv (--python), which has no pip of its own
    done = _run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--prefer-binary", str(wheel)]
    )
    if done.returncode != 0:
        log = done.stdout + done.stderr
        if "No module named pip" in log or "no such option: --python" in log:
            pytest.skip(f"this pip cannot install into another interpreter: {log.strip().splitlines()[-1]}")
        reason = next((s for s in _UNREACHABLE if s in log), None)
        if reason is not None:
            pytest.skip(f"the package index cannot be reached ({reason}): {log.strip().splitlines()[-1]}")
        pytest.fail(f"the wheel's declared dependencies do not install:\n{log[-4000:]}")
    work = tmp_path / "work"
    work.mkdir()
    done = _run([str(python), "-c", _CHECK], cwd=work)
    assert done.returncode == 0, done.stdout + done.stderr
    _check_report(json.loads(done.stdout.strip().splitlines()[-1]), env_dir)
    # its dependencies are its own, installed from the index, not the running environment's
    found = _run(
        [str(python), "-c", "import casadi, matplotlib, numpy; print(numpy.__file__, casadi.__file__)"], cwd=work
    )
    assert found.returncode == 0, found.stderr
    assert all(Path(f).resolve().is_relative_to(env_dir.resolve()) for f in found.stdout.split()), found.stdout
