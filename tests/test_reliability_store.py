"""Reliability of run and campaign folders: report never destroys, one writer per folder,
verified unit files, a stable fingerprint, and bad folders give a message, not a traceback."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from inquire_opt.cli import main
from inquire_opt.reporting.folders import load_records
from inquire_opt.running.campaign import run_campaign
from inquire_opt.running.config import CampaignConfig, CampaignError, Condition
from inquire_opt.running.store import CampaignFolder, records_checksum

ROOT = Path(__file__).resolve().parents[1]
OLD = ROOT / "tests" / "fixtures" / "old_campaign"  # written by the previous schema (fingerprint v1, unit v1)
BASE = {"n_trajectories": 8, "n_weights": 4, "n_queries": 2, "runs": 1, "n_test_states": 2, "performance": "samples"}
RUN = [
    "run",
    "-N",
    "8",
    "-M",
    "4",
    "--queries",
    "2",
    "--runs",
    "1",
    "--tests",
    "2",
    "--performance",
    "samples",
    "--agent",
    "inquire",
    "--quiet",
]
UNIT = "units/parameter_estimation/inquire-t0-r0.json"


def tiny(**base) -> CampaignConfig:
    return CampaignConfig(
        conditions=(Condition("parameter-estimation"),), agents=("inquire", "preferences-only"), base={**BASE, **base}
    )


def digests(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` except the derived tables and figures."""
    derived = {"auc.csv", "auc.md", ".lock"}
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name not in derived and "figures" not in p.parts
    }


@pytest.fixture
def old(tmp_path) -> Path:
    out = tmp_path / "old"
    shutil.copytree(OLD, out)
    return out


@pytest.fixture
def run_folder(tmp_path) -> Path:
    out = tmp_path / "run"
    assert main([*RUN, "--out", str(out)]) == 0
    path = out / "records.csv"  # a column this version does not know: kept by every report
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0] + ",note"] + [line + ",mine" for line in lines[1:]]) + "\n")
    return out


@pytest.fixture
def campaign(tmp_path) -> Path:
    out = tmp_path / "campaign"
    run_campaign(tiny(), out, backend="serial")
    return out


# ---------------------------------------------------------------- 1. report never destroys
@pytest.mark.parametrize("kind", ["old", "run_folder", "campaign"])
def test_report_in_place_and_with_out_never_rewrites_records(kind, request, tmp_path, capsys):
    folder = request.getfixturevalue(kind)
    before = digests(folder)
    assert main(["report", str(folder)]) == 0
    assert digests(folder) == before
    assert (folder / "auc.md").is_file() and (folder / "figures" / "distance.png").is_file()
    out = tmp_path / "report"
    assert main(["report", str(folder), "--out", str(out)]) == 0
    assert digests(folder) == before
    assert (out / ".inquire-opt-report").is_file() and (out / "auc.md").is_file()
    if kind == "run_folder":  # the copy is byte for byte: the unknown column is kept
        assert (out / "records.csv").read_bytes() == (folder / "records.csv").read_bytes()
        assert "note" in (out / "records.csv").read_text().splitlines()[0]
    assert main(["report", str(folder), "--out", str(out)]) == 0  # a report folder may be reported into again
    capsys.readouterr()


def test_report_out_onto_another_run_or_campaign_folder_is_refused(old, run_folder, capsys):
    for source, target in ((old, run_folder), (run_folder, old)):
        before = {p: p.read_bytes() for p in target.rglob("*") if p.is_file()}
        assert main(["report", str(source), "--out", str(target)]) == 2
        err = capsys.readouterr().err
        assert str(target) in err and "not a folder made by inquire-opt report" in err
        assert {p: p.read_bytes() for p in target.rglob("*") if p.is_file()} == before


# ---------------------------------------------------------------- 2. one writer per folder
HOLDER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from inquire_opt.running.campaign import run_campaign
    from inquire_opt.running.config import CampaignConfig
    config = CampaignConfig.from_json(__import__("json").loads(Path(sys.argv[2]).read_text()))
    def finish(folder, records, timings):  # hold the folder (its lock) until told to go on
        print("holding", flush=True)
        while not Path(sys.argv[3]).exists():
            time.sleep(0.05)
    run_campaign(config, sys.argv[1], backend="serial", finish=finish)
""")


def test_a_second_process_is_refused_with_the_holders_pid(tmp_path):
    out, spec, go = tmp_path / "c", tmp_path / "spec.json", tmp_path / "go"
    spec.write_text(json.dumps(tiny().to_json()))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(out), str(spec), str(go)],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    try:
        assert holder.stdout.readline().strip() == "holding"
        assert (out / ".lock").read_text().strip() == str(holder.pid)
        second = subprocess.run(
            [
                sys.executable,
                "-m",
                "inquire_opt.cli",
                "reproduce",
                "--resume",
                str(out),
                "--backend",
                "serial",
                "--quiet",
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
        )
        assert second.returncode == 2, second.stderr
        assert f"PID {holder.pid}" in second.stderr and "in use" in second.stderr
        assert "Traceback" not in second.stderr
        go.touch()
        assert holder.wait(timeout=120) == 0
    finally:
        go.touch()
        holder.wait(timeout=120)
        holder.stdout.close()
    # the lock went with its holder: resuming now works and finds everything finished
    third = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "reproduce", "--resume", str(out), "--backend", "serial", "--quiet"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert third.returncode == 0, third.stderr
    assert "0 learning runs" in third.stdout


def test_temp_clean_up_deletes_only_dead_writers_files_of_ours(campaign):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = campaign / "units" / "parameter_estimation" / f".inquire-t0-r0.json.{dead.pid}.tmp"
    live = campaign / f".campaign.json.{os.getppid()}.tmp"  # a live writer (not this process)
    for p in (stale, live):
        p.write_text("half")
    run_campaign(tiny(), campaign, resume=True, backend="serial")
    assert not stale.exists() and live.read_text() == "half"
    draft = campaign / ".draft.2024.tmp"  # a user's file that looks like ours: never deleted
    draft.write_text("my notes")
    with pytest.raises(CampaignError, match="draft"):
        run_campaign(tiny(), campaign, resume=True, backend="serial")
    assert draft.read_text() == "my notes"


# ---------------------------------------------------------------- 5. verified unit files
def _edit_unit(path: Path, edit, *, fix_checksum: bool) -> None:
    body = json.loads(path.read_text())
    edit(body)
    if fix_checksum:
        body["checksum"] = records_checksum(body["records"])
    path.write_text(json.dumps(body))


DAMAGE = {
    "checksum": (lambda b: b["records"][1].update(distance=0.0), False, "checksum"),
    "missing query": (lambda b: b["records"].pop(), True, "query indices"),
    "repeated query": (lambda b: b["records"][2].update(query=1), True, "query indices"),
    "other agent": (lambda b: b["records"][0].update(agent="binary-only"), True, "another unit"),
    "other condition": (lambda b: b["records"][0].update(condition="lds_static"), True, "another unit"),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_unit_is_listed_untouched_and_rerun_only_when_asked(damage, campaign, capsys):
    good = campaign.joinpath(UNIT).read_bytes()
    edit, fix, message = DAMAGE[damage]
    _edit_unit(campaign / UNIT, edit, fix_checksum=fix)
    damaged = campaign.joinpath(UNIT).read_bytes()
    with pytest.raises(CampaignError, match=message) as err:
        run_campaign(tiny(), campaign, resume=True, backend="serial")
    assert UNIT in str(err.value) and "--rerun-damaged" in str(err.value)
    assert main(["report", str(campaign)]) == 2  # the report checks the units too
    assert "--rerun-damaged" in capsys.readouterr().err
    assert campaign.joinpath(UNIT).read_bytes() == damaged
    argv = ["reproduce", "--resume", str(campaign), "--backend", "serial", "--quiet"]
    assert main([*argv, "--rerun-damaged"]) == 0
    assert "1 learning runs" in capsys.readouterr().out
    assert campaign.joinpath(UNIT + ".damaged").read_bytes() == damaged  # moved aside, never deleted
    assert json.loads(campaign.joinpath(UNIT).read_text())["records"] == json.loads(good)["records"]
    assert main(argv) == 0 and "0 learning runs" in capsys.readouterr().out  # the .damaged file is ours


def test_unit_condition_is_authoritative_and_checksum_is_stored(campaign):
    body = json.loads((campaign / UNIT).read_text())
    assert body["checksum"] == records_checksum(body["records"])
    config = CampaignFolder(campaign).config()
    records, _ = CampaignFolder(campaign).collect(config.experiments())
    assert {r["condition"] for r in records} == {"parameter_estimation"}


# ---------------------------------------------------------------- 6. the fingerprint
def test_fingerprint_hashes_only_non_default_values():
    assert tiny().fingerprint() == tiny(estimate="mean", beta=20.0, teacher="oracle").fingerprint()
    assert tiny().fingerprint() != tiny(beta=5.0).fingerprint()
    # pinned: a new ExperimentConfig field whose default keeps the records must not change it
    fixture = CampaignFolder(OLD).config()
    assert fixture.fingerprint() == "4fa8da49e748189a"


def test_a_folder_of_the_previous_schema_reports_and_resumes_as_finished(old, capsys):
    assert json.loads((old / "campaign.json").read_text())["fingerprint"] != CampaignFolder(old).config().fingerprint()
    assert main(["report", str(old)]) == 0
    assert main(["reproduce", "--resume", str(old), "--backend", "serial", "--quiet"]) == 0
    assert "0 learning runs" in capsys.readouterr().out
    meta = json.loads((old / "campaign.json").read_text())
    assert meta["status"] == "finished" and meta["fingerprint"] == "005be0292827937d"
    assert meta["defaults_version"] == 1  # finished: resumed, but it keeps the defaults it was made with


def test_published_results_stay_readable():
    records, _, k = load_records(ROOT / "results" / "paper")
    assert k == 20 and len(records) > 1000


# ---------------------------------------------------------------- 7/8. bad folders: a message, not a traceback
def _campaign_json(text):
    def make(root: Path) -> list[str]:
        shutil.copytree(OLD, root / "c")
        (root / "c" / "campaign.json").write_text(text)
        return ["report", str(root / "c")]

    return make


def _old_base(**base):
    meta = json.loads((OLD / "campaign.json").read_text())
    meta["base"].update(base)
    return _campaign_json(json.dumps(meta))


def _run_folder(config=None, records=None):
    def make(root: Path) -> list[str]:
        out = root / "r"
        assert main([*RUN, "--out", str(out)]) == 0
        if config is not None:
            (out / "config.json").write_text(config)
        if records is not None:
            (out / "records.csv").write_bytes(records(out / "records.csv"))
        return ["report", str(out)]

    return make


def _file(root: Path) -> Path:
    (root / "afile").write_text("x")
    return root / "afile"


BAD = {
    "campaign.json []": (_campaign_json("[]"), "not a campaign description"),
    "campaign.json {}": (_campaign_json("{}"), "not an inquire-opt campaign"),
    "campaign.json not JSON": (_campaign_json("{"), "corrupt"),
    "campaign n_queries three": (_old_base(n_queries="three"), "K (--queries) must be an integer"),
    "campaign unknown key": (_old_base(colour="blue"), "unknown campaign settings"),
    "campaign conditions": (
        _campaign_json(json.dumps({"format": "inquire-opt campaign v1", "conditions": 3, "agents": []})),
        "conditions must be a list",
    ),
    "config.json []": (_run_folder(config="[]"), "not a run configuration"),
    "config.json {}": (_run_folder(config="{}"), "names no domain"),
    "config n_queries three": (
        _run_folder(config='{"domain": "parameter-estimation", "n_queries": "three"}'),
        "must be an integer",
    ),
    "records not UTF-8": (
        _run_folder(records=lambda p: p.read_bytes().replace(b"inquire", b"inq\xff\xfeire")),
        "not UTF-8",
    ),
    "records non-numeric": (
        _run_folder(records=lambda p: p.read_bytes().replace(b",0,0,0,", b",0,0,zero,", 1)),
        "is not a number",
    ),
    "report --out under a file": (
        lambda root: ["report", str(OLD), "--out", str(_file(root) / "sub")],
        "cannot write the report",
    ),
    "report --out a file": (lambda root: ["report", str(OLD), "--out", str(_file(root))], "is a file"),
    "run --out under a file": (lambda root: [*RUN, "--out", str(_file(root) / "sub")], "cannot create output folder"),
    "reproduce --out under a file": (
        lambda root: [
            "reproduce",
            "--fast",
            "--conditions",
            "parameter_estimation",
            "--agents",
            "inquire",
            "--backend",
            "serial",
            "--quiet",
            "--out",
            str(_file(root) / "sub"),
        ],
        "cannot create output folder",
    ),
    "resume a folder that is not one": (lambda root: ["reproduce", "--resume", str(root)], "no campaign.json"),
    "rerun-damaged without resume": (lambda root: ["reproduce", "--fast", "--rerun-damaged"], "--resume"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_folder_inputs_exit_2_with_one_line(case, tmp_path, capsys):
    make, message = BAD[case]
    argv = make(tmp_path)
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("inquire-opt: error: ") and err.strip().count("\n") == 0, err
    assert message in err and "Traceback" not in err and "finished units are saved" not in err, err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_out_is_a_message(tmp_path, capsys):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        assert main(["report", str(OLD), "--out", str(out)]) == 2
        assert "cannot write the report" in capsys.readouterr().err
    finally:
        out.chmod(0o700)


def test_bad_folder_in_a_real_process_prints_no_traceback(tmp_path):
    shutil.copytree(OLD, tmp_path / "c")
    (tmp_path / "c" / "campaign.json").write_text("[]")
    proc = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "report", str(tmp_path / "c")],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("inquire-opt: error: ") and proc.stderr.strip().count("\n") == 0


def test_a_failing_report_marks_the_campaign_failed(tmp_path):
    def finish(folder, records, timings):
        raise RuntimeError("figures broke")

    with pytest.raises(RuntimeError):
        run_campaign(tiny(), tmp_path / "c", backend="serial", finish=finish)
    status = json.loads((tmp_path / "c" / "campaign.json").read_text())["status"]
    assert status.startswith("failed: RuntimeError: figures broke"), status


def test_a_crashing_run_marks_its_folder_failed(tmp_path, monkeypatch):
    import inquire_opt.cli.commands as cli

    def boom(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(cli, "run_unit", boom)
    with pytest.raises(RuntimeError):
        main([*RUN, "--out", str(tmp_path / "r")])
    status = json.loads((tmp_path / "r" / "config.json").read_text())["status"]
    assert status == "failed: RuntimeError: solver exploded"


def test_reproduce_with_an_unwritable_out_does_not_offer_a_resume(tmp_path, capsys):
    _file(tmp_path)
    assert (
        main(
            [
                "reproduce",
                "--fast",
                "--conditions",
                "parameter_estimation",
                "--agents",
                "inquire",
                "--backend",
                "serial",
                "--quiet",
                "--out",
                str(tmp_path / "afile" / "c"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "finished units are saved" not in err and "--resume" not in err


def test_report_refuses_to_write_through_a_link_out_of_the_folder(tmp_path):
    """A folder received from someone else may hold a figures/ link to elsewhere: report
    writes nothing through it."""
    run = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--domain",
                "parameter-estimation",
                "-N",
                "10",
                "-M",
                "4",
                "--queries",
                "2",
                "--runs",
                "1",
                "--tests",
                "1",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (run / "figures").symlink_to(elsewhere, target_is_directory=True)
    assert main(["report", str(run)]) == 2
    assert list(elsewhere.iterdir()) == []


def test_figures_are_written_with_the_ordinary_file_mode(tmp_path):
    """Figures go through the one atomic writer: no 0600 files, no temporary files left."""
    import os
    import stat

    run = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--domain",
                "parameter-estimation",
                "-N",
                "10",
                "-M",
                "4",
                "--queries",
                "2",
                "--runs",
                "1",
                "--tests",
                "1",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    assert main(["report", str(run)]) == 0
    umask = os.umask(0)
    os.umask(umask)
    for png in (run / "figures").iterdir():
        assert png.suffix in (".png", ".pdf", ".svg"), png.name  # no temporary file left
        assert stat.S_IMODE(png.stat().st_mode) == 0o666 & ~umask


def test_a_full_disk_is_a_message_and_keeps_the_last_complete_records(tmp_path):
    """A run folder on a 64 KB tmpfs: the disk fills while records are saved; the command ends
    with a message (no traceback) and the folder keeps the last complete records.csv."""
    import csv
    import shutil

    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        out = disk / "run"
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "inquire_opt.cli",
                "run",
                "--domain",
                "parameter-estimation",
                "-N",
                "10",
                "-M",
                "4",
                "--queries",
                "20",
                "--runs",
                "10",
                "--tests",
                "1",
                "--out",
                str(out),
                "--quiet",
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 2, proc.stderr[-2000:]
        assert "No space left" in proc.stderr and "Traceback" not in proc.stderr
        with open(out / "records.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert rows and len(rows) % 21 == 0  # whole units only: K + 1 records each
        assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)
        shutil.rmtree(disk, ignore_errors=True)


def test_folders_record_their_provenance(tmp_path):
    """config.json (and campaign.json) say what produced them: the package and library
    versions, Python, the core count, and the git commit when run from a checkout."""
    run = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--domain",
                "parameter-estimation",
                "-N",
                "10",
                "-M",
                "4",
                "--queries",
                "2",
                "--runs",
                "1",
                "--tests",
                "1",
                "--out",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    prov = json.loads((run / "config.json").read_text())["provenance"]
    assert prov["inquire_opt"] and prov["python"] and prov["cores"] >= 1
    assert prov["packages"]["numpy"] and prov["packages"]["casadi"]
    if (Path(__file__).resolve().parents[1] / ".git").exists():
        assert len(prov["git_commit"]) == 40 and isinstance(prov["git_dirty"], bool)
