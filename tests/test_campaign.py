"""Campaigns: the same records for any worker count, backend or interruption."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from inquire_opt.errors import ConfigurationError
from inquire_opt.running.campaign import run_campaign
from inquire_opt.running.config import CampaignConfig, CampaignError, Condition, iter_campaign_units
from inquire_opt.running.experiment import Unit, run_unit
from inquire_opt.running.store import CampaignFolder

ROOT = Path(__file__).resolve().parents[1]

BASE = {"n_trajectories": 12, "n_weights": 6, "n_queries": 3, "runs": 2, "n_test_states": 2, "performance": "samples"}


def tiny(**base) -> CampaignConfig:
    return CampaignConfig(
        conditions=(Condition("parameter-estimation"), Condition("lds", True)),
        agents=("inquire", "demo-only", "preferences-only"),
        base={**BASE, **base},
        domain_options={"lds": {"n_starts": 1}},
    )


def records_of(folder) -> list[dict]:
    config = CampaignFolder(folder).config()
    records, _ = CampaignFolder(folder).collect(config.experiments(), config.fingerprint())
    return records


@pytest.fixture(scope="module")
def serial_records(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "c"
    result = run_campaign(tiny(), out, backend="serial")
    assert result.status == "finished"
    return result.records


def test_units_cover_agents_that_apply(serial_records):
    units = {(r["condition"], r["agent"], r["run"]) for r in serial_records}
    # demonstrations do not exist in parameter estimation: demo-only runs on lds only
    assert ("parameter_estimation", "demo-only", 0) not in units
    assert ("lds_static", "demo-only", 1) in units
    assert len(units) == 2 * 2 + 3 * 2
    assert len(serial_records) == len(units) * (BASE["n_queries"] + 1)


def test_campaign_unit_equals_a_lone_run_unit(serial_records):
    """Preparing tasks and sample sets once, in other processes, changes no record."""
    cfg = tiny().experiments()["lds_static"]
    records, _ = run_unit(cfg, Unit("inquire", 0, 1))
    ours = [
        {k: v for k, v in r.items() if k != "condition"}
        for r in serial_records
        if r["condition"] == "lds_static" and r["agent"] == "inquire" and r["run"] == 1
    ]
    assert ours == json.loads(json.dumps(records))


def test_two_workers_give_the_same_records(serial_records, tmp_path):
    result = run_campaign(tiny(), tmp_path / "c", backend="local", workers=2)
    assert result.records == serial_records


@pytest.mark.slow  # starting a Ray instance takes minutes on 2 busy cores; .ci/run runs the slow tests
def test_tasks_and_runs_are_prepared_in_one_stream_then_the_units(serial_records, tmp_path, monkeypatch):
    """A run's sample sets do not wait for the tasks (a long task would idle the other workers):
    the executor gets every task and run preparation in one call, then the units; same records."""
    import inquire_opt.running.campaign as campaign
    from inquire_opt.running.executors import Executor

    streams: list[list[str]] = []

    class Recording(Executor):
        def map_unordered(self, calls):
            streams.append([f.__name__ for f, _ in calls])
            return super().map_unordered(calls)

    monkeypatch.setattr(campaign, "make_executor", lambda backend, workers: Recording())
    result = run_campaign(tiny(), tmp_path / "c", backend="serial")
    assert [sorted(set(s)) for s in streams] == [["_prepare_run_job", "_prepare_task_job"], ["_unit_job"]]
    assert streams[0].count("_prepare_run_job") == 2 * 2  # 2 conditions x 2 runs
    assert result.records == serial_records


def test_ray_backend_gives_the_same_records(serial_records, tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed (pip install 'inquire-opt[ray]')")
    import ray

    try:
        result = run_campaign(tiny(), tmp_path / "c", backend="ray", workers=2)
    finally:
        ray.shutdown()
    assert result.records == serial_records


def test_resume_runs_only_missing_units(serial_records, tmp_path):
    out = tmp_path / "c"
    run_campaign(tiny(), out, backend="serial")
    units = sorted((out / "units").rglob("*.json"))
    for path in units[::3]:
        path.unlink()
    (units[1].parent / f".{units[1].name}.123.tmp").write_text("half a unit")  # an interrupted write
    result = run_campaign(tiny(), out, resume=True, backend="serial")
    assert result.ran_units == len(units[::3])
    assert result.records == serial_records
    assert not list(out.rglob("*.tmp"))


def test_a_campaign_is_not_resumed_under_other_code_defaults(serial_records, tmp_path):
    """campaign.json keeps the code-defaults version its records were made with; a resume that
    would add units made under other defaults is refused, naming both versions."""
    from inquire_opt.running.config import DEFAULTS_VERSION

    out = tmp_path / "c"
    run_campaign(tiny(), out, backend="serial")
    meta_path = out / "campaign.json"
    assert json.loads(meta_path.read_text())["defaults_version"] == DEFAULTS_VERSION
    next(iter(sorted((out / "units").rglob("*.json")))).unlink()
    meta = json.loads(meta_path.read_text())
    meta["defaults_version"] = DEFAULTS_VERSION - 1
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(CampaignError, match=f"version {DEFAULTS_VERSION - 1}.*1 missing units"):
        run_campaign(tiny(), out, resume=True, backend="serial")
    del meta["defaults_version"]  # a folder written before the version was kept: version 1
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(CampaignError, match="version 1"):
        run_campaign(tiny(), out, resume=True, backend="serial")
    meta["defaults_version"] = DEFAULTS_VERSION
    meta_path.write_text(json.dumps(meta))
    result = run_campaign(tiny(), out, resume=True, backend="serial")
    assert result.ran_units == 1 and result.records == serial_records
    assert json.loads(meta_path.read_text())["defaults_version"] == DEFAULTS_VERSION


def test_a_corrupt_unit_file_is_reported_not_overwritten(tmp_path):
    out = tmp_path / "c"
    run_campaign(tiny(), out, backend="serial")
    victim = sorted((out / "units").rglob("*.json"))[2]
    victim.write_text('{"format": "inquire-opt unit v1", "records": [')  # cut short
    before = victim.read_bytes()
    with pytest.raises(CampaignError, match="corrupt") as err:
        run_campaign(tiny(), out, resume=True, backend="serial")
    assert victim.relative_to(out).as_posix() in str(err.value)
    assert victim.read_bytes() == before


def test_foreign_files_are_reported(tmp_path):
    out = tmp_path / "c"
    run_campaign(tiny(), out, backend="serial")
    stray = out / "units" / "lds_static" / "notes.json"
    stray.write_text("{}")
    other = out / "my-plot.png"
    other.write_bytes(b"not ours")
    with pytest.raises(CampaignError) as err:
        run_campaign(tiny(), out, resume=True, backend="serial")
    assert "units/lds_static/notes.json" in str(err.value) and "my-plot.png" in str(err.value)
    assert stray.read_text() == "{}" and other.read_bytes() == b"not ours"


def test_a_unit_of_another_campaign_is_reported(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run_campaign(tiny(), a, backend="serial")
    run_campaign(tiny(seed=1), b, backend="serial")
    rel = "units/lds_static/inquire-t0-r0.json"
    (a / rel).write_bytes((b / rel).read_bytes())
    with pytest.raises(CampaignError, match="another campaign"):
        run_campaign(tiny(), a, resume=True, backend="serial")


def test_resume_refuses_other_settings_and_new_folders_refuse_old_ones(tmp_path):
    out = tmp_path / "c"
    run_campaign(tiny(), out, backend="serial")
    with pytest.raises(CampaignError, match="another campaign"):
        run_campaign(tiny(seed=3), out, resume=True, backend="serial")
    with pytest.raises(ConfigurationError, match="not empty"):
        run_campaign(tiny(), out, backend="serial")
    with pytest.raises(CampaignError, match="not a campaign folder"):
        run_campaign(tiny(), tmp_path / "nothing", resume=True, backend="serial")


def test_bad_campaign_settings_write_nothing(tmp_path):
    with pytest.raises(ConfigurationError, match="backend"):
        run_campaign(tiny(), tmp_path / "a", backend="threads")
    with pytest.raises(ConfigurationError):
        run_campaign(CampaignConfig((Condition("lds", True),), ("inquire",), {"runs": 0}), tmp_path / "b")
    with pytest.raises(ConfigurationError, match="agent"):
        run_campaign(CampaignConfig((Condition("lds", True),), ("inquirer",), BASE), tmp_path / "c")
    with pytest.raises(ConfigurationError, match="workers"):
        run_campaign(tiny(), tmp_path / "d", workers=0)
    assert not any(tmp_path.iterdir())


_CHILD = textwrap.dedent(
    """
    import signal, sys
    # a shell starting background jobs without job control sets SIGINT to be ignored, and
    # Python then keeps it ignored: restore Ctrl-C's KeyboardInterrupt, as in a terminal
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.path.insert(0, {tests!r})
    from test_campaign import tiny
    from inquire_opt.running.campaign import run_campaign
    run_campaign(tiny(**{kill_size!r}), {out!r}, backend="local", workers=2, resume={resume})
    """
)


# units big enough (about a second each) that a signal lands while the campaign still runs
KILL_SIZE = {"runs": 4, "n_trajectories": 60, "n_queries": 4}


def _start(out: Path, resume: bool) -> subprocess.Popen:
    code = _CHILD.format(tests=str(ROOT / "tests"), out=str(out), resume=resume, kill_size=KILL_SIZE)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


def _wait_for_units(out: Path, n: int, proc: subprocess.Popen, timeout: float = 240.0) -> None:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if len(list((out / "units").rglob("*.json"))) >= n:
            return
        if proc.poll() is not None:
            _, err = proc.communicate()
            raise AssertionError(f"campaign ended early: {err.decode()[-2000:]}")
        time.sleep(0.05)
    raise AssertionError("no units appeared")


@pytest.mark.parametrize("how", ["kill", "interrupt"])
def test_resume_after_a_kill_gives_the_uninterrupted_records(tmp_path, how):
    reference = run_campaign(tiny(**KILL_SIZE), tmp_path / "ref", backend="serial").records
    out = tmp_path / "c"
    proc = _start(out, resume=False)
    _wait_for_units(out, 3, proc)
    if how == "kill":  # the whole process group: the driver and its workers, no clean-up
        os.killpg(proc.pid, signal.SIGKILL)
    else:  # Ctrl-C
        os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)  # also closes the pipes
    total = len(list(iter_campaign_units(tiny(**KILL_SIZE).experiments())))
    finished = len(list((out / "units").rglob("*.json")))
    assert finished < total, "the campaign finished before it was stopped; the test proves nothing"
    if how == "interrupt":
        assert json.loads((out / "campaign.json").read_text())["status"] == "interrupted"
    resumed = run_campaign(tiny(**KILL_SIZE), out, resume=True, backend="local", workers=2)
    assert resumed.ran_units == total - finished
    assert resumed.records == reference


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(p) for p in out]


@pytest.mark.slow  # ~15 s of worker processes; the resume-identity tests above stay in the default run
def test_a_killed_worker_stops_the_campaign_and_resume_completes_it(tmp_path):
    reference = run_campaign(tiny(**KILL_SIZE), tmp_path / "ref", backend="serial").records
    out = tmp_path / "c"
    proc = _start(out, resume=False)
    _wait_for_units(out, 3, proc)
    # loky's workers are the driver's children running loky's worker entry point: kill one
    workers = [
        pid
        for pid in _children(proc.pid)
        if b"loky" in Path(f"/proc/{pid}/cmdline").read_bytes()
        and b"resource_tracker" not in Path(f"/proc/{pid}/cmdline").read_bytes()
    ]
    assert workers, "no worker processes found"
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    total = len(list(iter_campaign_units(tiny(**KILL_SIZE).experiments())))
    finished = len(list((out / "units").rglob("*.json")))
    if finished == total:
        pytest.skip("the campaign finished before the worker was killed")
    assert proc.returncode != 0
    status = json.loads((out / "campaign.json").read_text())["status"]
    assert status.startswith("failed"), status
    resumed = run_campaign(tiny(**KILL_SIZE), out, resume=True, backend="local", workers=2)
    assert resumed.records == reference


@pytest.mark.slow  # ~15 s of worker processes; the resume-identity tests above stay in the default run
def test_sigterm_stops_the_campaign_and_its_workers_and_resume_completes_it(tmp_path):
    """SIGTERM to the driver alone (as a scheduler or `kill` sends it) is handled like Ctrl-C:
    status "interrupted", no loky worker left running, and resume gives the uninterrupted records."""
    reference = run_campaign(tiny(**KILL_SIZE), tmp_path / "ref", backend="serial").records
    out = tmp_path / "c"
    code = _CHILD.replace(
        "\nrun_campaign(",
        "\nfrom inquire_opt.running.executors import terminate_as_interrupt\n"
        "with terminate_as_interrupt():\n    run_campaign(",
    )
    assert "terminate_as_interrupt():" in code
    code = code.format(tests=str(ROOT / "tests"), out=str(out), resume=False, kill_size=KILL_SIZE)
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    _wait_for_units(out, 3, proc)
    workers = [pid for pid in _children(proc.pid) if b"loky" in Path(f"/proc/{pid}/cmdline").read_bytes()]
    assert workers, "no worker processes found"
    os.kill(proc.pid, signal.SIGTERM)
    proc.communicate(timeout=120)
    total = len(list(iter_campaign_units(tiny(**KILL_SIZE).experiments())))
    finished = len(list((out / "units").rglob("*.json")))
    assert finished < total, "the campaign finished before SIGTERM; the test proves nothing"
    assert json.loads((out / "campaign.json").read_text())["status"] == "interrupted"
    deadline = time.time() + 30
    while time.time() < deadline and any(Path(f"/proc/{pid}").exists() for pid in workers):
        time.sleep(0.5)
    alive = [
        pid for pid in workers if Path(f"/proc/{pid}").exists() and b"loky" in Path(f"/proc/{pid}/cmdline").read_bytes()
    ]
    assert not alive, f"loky workers still running after SIGTERM: {alive}"
    resumed = run_campaign(tiny(**KILL_SIZE), out, resume=True, backend="local", workers=2)
    assert resumed.records == reference
