"""Interrupts end the work without a traceback (issue 29, item 6): a second signal during the
shutdown, a SIGINT to a worker, a SIGKILL of the driver (no worker left running, and the folder
resumes to the uninterrupted records), a robustness study stopped in its first level or in a
level's report (it resumes)."""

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

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
CHILD = textwrap.dedent("""
    import signal, sys
    signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal (a test runner may ignore it)
    {patch}
    from inquire_opt.cli import console_main  # the inquire-opt program itself
    console_main(sys.argv[1:])
""")
#: a campaign long enough (a dozen seconds on 2 workers) that signals land while it runs
CAMPAIGN = [
    "reproduce",
    "--fast",
    "--conditions",
    "parameter_estimation,lds_static",
    "--agents",
    "inquire,preferences-only,demo-only",
    "--runs",
    "3",
    "--quiet",
    "--workers",
    "2",
]
STUDY = [
    "robustness",
    "--fast",
    "--levels",
    "perfect,mild",
    "--conditions",
    "parameter-estimation",
    "--agents",
    "inquire,preferences-only",
    "--backend",
    "serial",
    "--quiet",
]


def _start(argv, cwd: Path, patch: str = "") -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", CHILD.format(patch=patch), *argv],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait(predicate, proc: subprocess.Popen, timeout: float = 240.0) -> None:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if predicate():
            return
        if proc.poll() is not None:
            raise AssertionError(f"the command ended early: {proc.communicate()[1][-2000:]}")
        time.sleep(0.05)
    raise AssertionError("the command made no progress")


def _units(out: Path) -> int:
    return len(list((out / "units").rglob("*.json")))


def _end(proc: subprocess.Popen, timeout: float = 120.0) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        raise AssertionError(f"the command hung after the signal: {err[-2000:]}") from None
    return proc.returncode, err


def _workers(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    found = []
    for p in out:
        try:
            cmd = Path(f"/proc/{p}/cmdline").read_bytes()
        except OSError:
            continue
        if b"loky" in cmd and b"resource_tracker" not in cmd:
            found.append(int(p))
    return found


def _alive(pids) -> list[int]:
    alive = []
    for p in pids:
        try:
            if b"loky" in Path(f"/proc/{p}/cmdline").read_bytes():
                alive.append(p)
        except OSError:
            pass
    return alive


@pytest.mark.parametrize(
    "signals, gap, group",
    [
        ([signal.SIGINT, signal.SIGINT], 0.05, True),
        ([signal.SIGINT] * 3, 0.01, True),
        ([signal.SIGTERM, signal.SIGINT], 0.05, False),
    ],
    ids=["two SIGINTs", "three SIGINTs 10 ms apart", "SIGTERM then SIGINT to the driver"],
)
def test_signals_during_the_shutdown_print_no_traceback(signals, gap, group, tmp_path):
    out = tmp_path / "c"
    proc = _start([*CAMPAIGN, "--out", str(out)], tmp_path)
    _wait(lambda: _units(out) >= 1, proc)
    workers = _workers(proc.pid)
    for s in signals:
        (os.killpg if group else os.kill)(proc.pid, s)
        time.sleep(gap)
    code, err = _end(proc)
    assert code == 130 and "Traceback" not in err, err[-3000:]
    assert f"continue with: inquire-opt reproduce --resume {out}" in err
    assert json.loads((out / "campaign.json").read_text())["status"] == "interrupted"
    deadline = time.time() + 20
    while time.time() < deadline and _alive(workers):
        time.sleep(0.2)
    assert not _alive(workers)


@pytest.mark.slow  # 15-30 s of worker processes; .ci/run runs the slow tests
def test_a_sigint_to_a_worker_does_not_break_the_campaign(tmp_path):
    out = tmp_path / "c"
    proc = _start([*CAMPAIGN, "--out", str(out)], tmp_path)
    _wait(lambda: _units(out) >= 1 and _workers(proc.pid), proc)
    os.kill(_workers(proc.pid)[0], signal.SIGINT)  # the driver alone handles Ctrl-C
    code, err = _end(proc, 600)
    assert code == 0 and "Traceback" not in err and "BrokenProcessPool" not in err, err[-3000:]


def _reference(tmp_path: Path) -> list[dict]:
    from inquire_opt.running.campaign import run_campaign
    from inquire_opt.running.store import CampaignFolder

    ref = tmp_path / "ref"
    assert (
        subprocess.run(
            [sys.executable, "-m", "inquire_opt.cli", *CAMPAIGN, "--backend", "serial", "--out", str(ref)],
            env=ENV,
            cwd=tmp_path,
            capture_output=True,
            timeout=900,
        ).returncode
        == 0
    )
    config = CampaignFolder(ref).config()
    del run_campaign
    return CampaignFolder(ref).collect(config.experiments())[0]


@pytest.mark.slow  # 15-30 s of worker processes; .ci/run runs the slow tests
def test_a_sigkill_of_the_driver_leaves_no_worker_and_the_folder_resumes_identically(tmp_path):
    from inquire_opt.running.store import CampaignFolder

    out = tmp_path / "c"
    proc = _start([*CAMPAIGN, "--out", str(out)], tmp_path)
    _wait(lambda: _units(out) >= 2 and len(_workers(proc.pid)) == 2, proc)
    workers = _workers(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)  # the driver alone, no clean-up
    proc.communicate(timeout=60)
    deadline = time.time() + 15
    while time.time() < deadline and _alive(workers):
        time.sleep(0.2)
    assert not _alive(workers), "workers still running after their driver was killed"
    resumed = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "reproduce", "--resume", str(out), "--workers", "2", "--quiet"],
        env=ENV,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    config = CampaignFolder(out).config()
    assert CampaignFolder(out).collect(config.experiments())[0] == _reference(tmp_path)


def test_a_study_stopped_in_its_first_level_resumes(tmp_path):
    out = tmp_path / "s"
    proc = _start([*STUDY, "--runs", "3", "--out", str(out)], tmp_path)
    _wait(lambda: (out / "perfect" / "units").is_dir() and _units(out / "perfect") >= 1, proc)
    os.killpg(proc.pid, signal.SIGINT)
    code, err = _end(proc)
    assert code == 130 and "Traceback" not in err and f"robustness --resume {out}" in err, err[-2000:]
    assert not (out / "mild").exists(), "the study got past its first level; the test proves nothing"
    resumed = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "robustness", "--resume", str(out), "--backend", "serial", "--quiet"],
        env=ENV,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert json.loads((out / "mild" / "campaign.json").read_text())["status"] == "finished"


_INTERRUPTED_REPORT = """
import os, time
import inquire_opt.reporting.report as _report
_write = _report.write_report
def _slow(*args, **kwargs):  # a Ctrl-C while a level's report draws its figures
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(2)
    return _write(*args, **kwargs)
_report.write_report = _slow
"""


def test_a_sigint_during_a_levels_report_prints_no_traceback(tmp_path):
    out = tmp_path / "s"
    proc = _start([*STUDY, "--out", str(out)], tmp_path, patch=_INTERRUPTED_REPORT)
    code, err = _end(proc, 600)
    assert code == 130 and "Traceback" not in err, err[-2000:]
    assert f"robustness --resume {out}" in err


def test_a_run_given_two_sigints_prints_no_traceback(tmp_path):
    out = tmp_path / "r"
    proc = _start(
        [
            "run",
            "-N",
            "60",
            "-M",
            "10",
            "--queries",
            "4",
            "--runs",
            "6",
            "--tests",
            "2",
            "--quiet",
            "--performance",
            "samples",
            "--out",
            str(out),
        ],
        tmp_path,
    )
    _wait(lambda: (out / "units.csv").is_file(), proc)
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    code, err = _end(proc)
    assert code == 130 and "Traceback" not in err, err[-2000:]
    assert json.loads((out / "config.json").read_text())["status"] == "interrupted"
