"""Plugins from a researcher's own package (``tests/fixtures/labplugins``, outside the source tree).

The fixture package defines a domain, a fifth interaction type (a choice among
three trajectories), a teacher and a weight solver; they are reached by
``package.module:Name`` references, by runtime registration and by entry points,
from Python, the CLI and a 2-worker campaign.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.registry import plugin_snapshot
from inquire_opt.teachers.oracle import ORACLE_ANSWERS

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures"
TRIPLE = "labplugins.triple:ChoiceOfThree"


def _env(extra: Path | None = None) -> dict:
    paths = [str(FIXTURES)] + ([str(extra)] if extra else []) + [os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in paths if p), "OPENBLAS_NUM_THREADS": "1"}


def _python(code: str, extra: Path | None = None, timeout: int = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=_env(extra),
        timeout=timeout,
        cwd=str(ROOT),
    )


@pytest.fixture
def labplugins(monkeypatch):
    """The fixture package on sys.path; every name its import registers is removed afterwards."""
    monkeypatch.syspath_prepend(str(FIXTURES))
    yield
    for name in ("choice-of-three", TRIPLE):
        io.INTERACTIONS.unregister(name)
    ORACLE_ANSWERS.unregister("choice-of-three")
    for module in [m for m in sys.modules if m == "labplugins" or m.startswith("labplugins.")]:
        del sys.modules[module]


def test_references_reach_every_kind_of_plugin(labplugins):
    domain = io.make_domain("labplugins.toy:ToyDomain", spread=0.5)
    rng = np.random.default_rng(0)
    samples = domain.sample_trajectories(domain.random_state(rng), 9, rng)
    assert samples.phi.shape == (9, 3)
    triple = io.get_interaction(TRIPLE)
    assert triple.name == "choice-of-three" and io.get_interaction("choice-of-three") is triple
    assert "choice-of-three-only" in io.agent_names()
    w = domain.random_weights(rng)
    teacher = io.make_teacher("labplugins.teacher:EpsilonTeacher", domain, w, epsilon=0.0, n_trajectories=20)
    query = triple.make_query(1, samples)
    assert teacher.answer(query, rng) == int(np.argmax(query.trajectories.phi @ w))
    solver = io.make_solver("labplugins.solver:SphereSearch", candidates=500)
    feedback = io.FeedbackSet.from_feedback([io.Feedback(query, teacher.answer(query, rng))], beta=20.0)
    assert solver.fit(feedback, np.eye(3)[:1]).status is io.SolverStatus.OPTIMAL


def test_bad_references_say_what_is_wrong(labplugins):
    with pytest.raises(io.ConfigurationError, match="cannot import 'nosuch_pkg.mod'"):
        io.make_domain("nosuch_pkg.mod:Thing")
    with pytest.raises(io.ConfigurationError, match="has no attribute 'Nope'"):
        io.make_domain("labplugins.toy:Nope")
    with pytest.raises(io.ConfigurationError, match="not an? InteractionType"):
        io.get_interaction("labplugins.toy:ToyDomain")
    with pytest.raises(io.ConfigurationError, match="not a Teacher subclass"):
        io.make_teacher("labplugins.toy:ToyDomain", io.make_domain("parameter-estimation"), np.eye(8)[0])
    with pytest.raises(
        io.ConfigurationError, match=r"unknown option\(s\) \['epsilon'\] for teacher 'oracle'; known: alpha"
    ):
        io.make_teacher("oracle", io.make_domain("parameter-estimation"), np.eye(8)[0], epsilon=0.1)
    with pytest.raises(io.UnknownNameError, match="package.module:Name"):
        io.make_domain("toy")


def test_new_type_is_offered_by_inquire_on_a_built_in_domain(labplugins):
    """Domains opt out of types instead of listing them: a registered fifth type is offered
    on the linear system beside the paper's four, scored by the dense gain, and asked."""
    io.get_interaction(TRIPLE)
    lds = io.make_domain("lds", n_starts=1)
    assert lds.interactions == ("demonstration", "preference", "correction", "binary", "choice-of-three")
    agent = io.make_agent("inquire", lds, sizes=io.SampleSizes(n_trajectories=30, n_weights=8))
    rng = np.random.default_rng(2)
    agent.reset(rng)
    selection = agent.select(lds.random_state(rng), rng)
    assert set(selection.values) == {"demonstration", "preference", "correction", "binary", "choice-of-three"}
    assert all(np.isfinite(v) and v >= 0 for v in selection.values.values())
    # the single-type agent of the new type learns on the linear system from the oracle
    config = io.ExperimentConfig(
        domain="lds",
        agents=("choice-of-three-only", "inquire"),
        n_trajectories=30,
        n_weights=8,
        n_queries=3,
        runs=1,
        n_test_states=2,
        performance="samples",
        domain_options={"n_starts": 1},
        costs={**io.PAPER_COSTS, "choice-of-three": 8.0},
        interactions=("preference", TRIPLE),
    ).resolve()
    records, _ = io.run_experiment(config)
    asked = {r["interaction"] for r in records if r["agent"] == "choice-of-three-only" and r["query"] > 0}
    assert asked == {"choice-of-three"}
    assert {r["interaction"] for r in records if r["agent"] == "inquire" and r["query"] > 0} <= {
        "preference",
        "choice-of-three",
    }


def test_runtime_registrations_are_snapshotted_for_workers(labplugins):
    from labplugins.toy import ToyDomain

    io.DOMAINS.register("toy-runtime", ToyDomain)
    try:
        snapshot = {(kind, name) for kind, name, _ in plugin_snapshot()}
        assert ("domain", "toy-runtime") in snapshot
        assert not any(name in ("lds", "preference", "oracle", "gradient-ascent") for _, name in snapshot)
    finally:
        io.DOMAINS.unregister("toy-runtime")


def test_cli_runs_a_domain_type_teacher_and_solver_of_a_users_package(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "inquire_opt.cli",
        "run",
        "--domain",
        "labplugins.toy:ToyDomain",
        "--domain-option",
        "spread=0.5",
        "--plugin",
        "labplugins.triple",
        "--agent",
        "inquire",
        "--agent",
        "choice-of-three-only",
        "--teacher",
        "labplugins.teacher:EpsilonTeacher",
        "--teacher-option",
        "epsilon=0.2",
        "--solver",
        "labplugins.solver:SphereSearch",
        "--solver-option",
        "candidates=400",
        "--costs",
        "choice-of-three=8",
        "-N",
        "30",
        "-M",
        "10",
        "--queries",
        "4",
        "--runs",
        "2",
        "--tests",
        "2",
        "--quiet",
        "--out",
        str(out),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=300, cwd=str(ROOT))
    assert proc.returncode == 0, proc.stderr
    config = json.loads((out / "config.json").read_text())
    assert config["teacher"] == "labplugins.teacher:EpsilonTeacher" and config["teacher_options"] == {"epsilon": 0.2}
    assert config["domain_options"] == {"spread": 0.5} and config["solver_options"] == {"candidates": 400}
    assert config["interactions"][-1] == "choice-of-three" and config["plugins"] == ["labplugins.triple"]
    rows = (out / "records.csv").read_text().splitlines()
    # records.csv leads with the condition column (intended: run folders carry it too)
    assert any(",choice-of-three," in r for r in rows if r.split(",")[1] == "choice-of-three-only")
    # an unknown plugin module is a message, not a traceback
    bad = subprocess.run(
        cmd[:4] + ["--plugin", "labplugins.nope", "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=60,
        cwd=str(ROOT),
    )
    assert bad.returncode == 2 and "cannot import plugin module 'labplugins.nope'" in bad.stderr
    assert not (tmp_path / "x").exists()


def test_two_worker_campaign_with_plugins_gives_the_serial_records(tmp_path):
    """A domain registered at run time (not importable by name in a fresh worker), a type,
    teacher and solver by reference: 2 loky workers give exactly the serial records."""
    proc = _python(f"""
        import json
        import inquire_opt as io
        from labplugins.toy import ToyDomain

        io.DOMAINS.register("toy", ToyDomain)  # the user's own registration, in the driver only
        base = {{"n_trajectories": 24, "n_weights": 8, "n_queries": 3, "runs": 2, "n_test_states": 2,
                 "performance": "samples", "interactions": ["preference", "{TRIPLE}"],
                 "costs": {{"demonstration": 20, "preference": 10, "correction": 15, "binary": 5, "choice-of-three": 8}},
                 "teacher": "labplugins.teacher:EpsilonTeacher", "teacher_options": {{"epsilon": 0.3}},
                 "solver": "labplugins.solver:SphereSearch", "solver_options": {{"candidates": 300}}}}
        config = io.CampaignConfig((io.Condition("toy"), io.Condition("toy", True)), ("inquire", "choice-of-three-only"), base)
        serial = io.run_campaign(config, r"{tmp_path / "serial"}", backend="serial")
        local = io.run_campaign(config, r"{tmp_path / "local"}", workers=2, backend="local")
        print(json.dumps({{"same": serial.records == local.records, "n": len(serial.records),
                          "types": sorted({{r["interaction"] for r in serial.records}})}}))
    """)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["same"] and result["n"] == 2 * 2 * 2 * 4
    assert "choice-of-three" in result["types"]


def test_entry_points_of_an_installed_plugin_package(tmp_path):
    """A package that declares ``[inquire_opt.domains]`` and ``[inquire_opt.interactions]``
    entry points is found by name without any import or reference."""
    dist = tmp_path / "labplugins-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: labplugins\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[inquire_opt.domains]\ntoy-ep = labplugins.toy:ToyDomain\n\n"
        f"[inquire_opt.interactions]\ntriple-ep = {TRIPLE}\n"
    )
    proc = _python(
        """
        import inquire_opt as io
        d = io.make_domain("toy-ep")
        t = io.get_interaction("triple-ep")
        print(type(d).__name__, t.name)
    """,
        extra=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["ToyDomain", "choice-of-three"]


_MYLAB = '''
import os
from pathlib import Path

from inquire_opt.domains.lds import LinearDynamicalSystem

with open(Path(__file__).with_name("imported.txt"), "a") as f:  # one line per import, so a test can count them
    f.write(f"{os.getpid()}\\n")


class Reach(LinearDynamicalSystem):
    """The linear system under a lab's own name."""
'''


def _console_script() -> Path:
    script = Path(sys.executable).parent / "inquire-opt"
    if not script.is_file():
        pytest.skip(f"no inquire-opt console script beside {sys.executable} (the package is not installed)")
    return script


def test_plugin_module_in_the_working_directory_without_pythonpath(tmp_path):
    """``inquire-opt run --plugin mylab`` from the folder holding mylab.py (the console script, whose
    sys.path does not hold the working directory, and no PYTHONPATH) finds the module; a folder read back
    from there still imports it only when named again with --plugin."""
    (tmp_path / "mylab.py").write_text(_MYLAB)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"OPENBLAS_NUM_THREADS": "1"}
    script = _console_script()
    small = ["--agent", "inquire", "-N", "12", "-M", "6", "--queries", "2", "--runs", "1", "--tests", "2", "--quiet"]
    run = subprocess.run(
        [str(script), "run", "--plugin", "mylab", "--domain", "mylab:Reach", *small, "--out", "lab"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert json.loads((tmp_path / "lab" / "config.json").read_text())["domain"] == "mylab:Reach"
    assert (tmp_path / "lab" / "records.csv").read_text().count("\n") == 1 + 3  # a header, K + 1 records
    imports = (tmp_path / "imported.txt").read_text().split()
    # without --plugin the folder's configuration does not import mylab, although mylab.py is right there
    (tmp_path / "imported.txt").unlink()
    report = subprocess.run(
        [str(script), "report", "lab", "--formats", "png"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=300,
    )
    assert report.returncode == 2 and "--trust-folder-plugins" in report.stderr, report.stderr[-2000:]
    assert not (tmp_path / "imported.txt").exists()
    # a module that is neither installed nor in the working directory is still a one-line error
    bad = subprocess.run(
        [str(script), "run", "--plugin", "notmylab", *small, "--out", "x"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert bad.returncode == 2 and "cannot import plugin module 'notmylab'" in bad.stderr
    assert imports and not (tmp_path / "x").exists()


def test_working_directory_plugins_changes_sys_path_only_for_a_module_found_there(tmp_path, monkeypatch):
    from inquire_opt import registry
    from inquire_opt.registry import working_directory_plugins

    monkeypatch.setattr(registry, "_ADDED_PATHS", [])
    (tmp_path / "mylab.py").write_text("X = 1\n")
    (tmp_path / "json.py").write_text("raise SystemExit('the standard library was shadowed')\n")
    monkeypatch.setattr(sys, "path", list(sys.path))
    before = list(sys.path)
    assert working_directory_plugins(["json", "numpy.linalg"], tmp_path) is None  # installed: found where they are
    assert working_directory_plugins(["elsewhere"], tmp_path) is None and sys.path == before
    assert working_directory_plugins(["mylab"], tmp_path) == str(tmp_path.resolve())
    assert sys.path == before + [str(tmp_path.resolve())]  # appended: it shadows nothing installed
    assert registry.added_plugin_paths() == (str(tmp_path.resolve()),)  # what the Ray backend passes on
