"""Reliability of run and campaign folders read back (issue 29, items 1, 2, 7, 10): a resume or a
report refuses a folder that was changed after it was written (checksums, a fingerprint computed
from the settings, a refusal naming what changed), imports no code a folder names unless the user
names it again, tabulates no impossible record, reads no folder a writer holds, and writes
nothing before the command is checked."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import inquire_opt.cli.commands as commands
from inquire_opt._io import FolderLock, csv_text, read_csv
from inquire_opt.cli import main
from inquire_opt.running.campaign import run_campaign
from inquire_opt.running.config import CampaignConfig, CampaignError, Condition
from inquire_opt.running.executors import cap_workers, usable_cores
from inquire_opt.running.store import CampaignFolder, records_checksum

ROOT = Path(__file__).resolve().parents[1]
OLD_RUN = ROOT / "tests" / "fixtures" / "old_run"  # written before checksums: 1 of 2 units, interrupted
RUN = [
    "run",
    "-N",
    "8",
    "-M",
    "4",
    "--queries",
    "2",
    "--runs",
    "2",
    "--tests",
    "2",
    "--performance",
    "samples",
    "--agent",
    "inquire",
    "--agent",
    "preferences-only",
    "--seed",
    "3",
    "--quiet",
]
OLD_RUN_ARGS = [
    "run",
    "-N",
    "8",
    "-M",
    "4",
    "--queries",
    "2",
    "--runs",
    "2",
    "--tests",
    "2",
    "--performance",
    "samples",
    "--agent",
    "inquire",
    "--seed",
    "3",
    "--quiet",
]
BASE = {"n_trajectories": 8, "n_weights": 4, "n_queries": 2, "runs": 1, "n_test_states": 2, "performance": "samples"}


def tiny(**base) -> CampaignConfig:
    return CampaignConfig(
        conditions=(Condition("parameter-estimation"),), agents=("inquire", "preferences-only"), base={**BASE, **base}
    )


def _interrupted(out: Path, argv=RUN, after: int = 3) -> None:
    """``run`` into ``out``, interrupted (as by Ctrl-C) after ``after`` units."""
    real, count = commands.run_unit, [0]

    def flaky(*args, **kwargs):
        count[0] += 1
        if count[0] > after:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    commands.run_unit = flaky
    try:
        assert main([*argv, "--out", str(out)]) == 130
    finally:
        commands.run_unit = real


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """Folders made once per module, copied by each test: an interrupted run (3 of 4 units), the
    same run uninterrupted, and a campaign."""
    root = tmp_path_factory.mktemp("made")
    _interrupted(root / "interrupted")
    assert main([*RUN, "--out", str(root / "whole")]) == 0
    run_campaign(tiny(), root / "campaign", backend="serial")
    return {"interrupted": root / "interrupted", "whole": root / "whole", "campaign": root / "campaign"}


def _copy(made, name: str, tmp_path: Path) -> Path:
    out = tmp_path / name
    shutil.copytree(made[name], out, ignore=shutil.ignore_patterns(".lock"))
    return out


def _rows(path: Path) -> list[dict]:
    return read_csv(path)


def _write_rows(path: Path, rows: list[dict]) -> None:
    path.write_text(csv_text(rows, list(rows[0])))


def _refused(argv, capsys, *fragments) -> str:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("inquire-opt: error: ") and err.strip().count("\n") == 0, err
    assert "[Errno" not in err and all(f in err for f in fragments), err
    return err


# ---------------------------------------------------------------- item 1: a run folder is not mixed on --resume
def _cell(key, value, index=1):
    def edit(r: Path):
        rows = _rows(r / "records.csv")
        rows[index][key] = value
        _write_rows(r / "records.csv", rows)

    return edit


def _units_claim(r: Path):
    rows = _rows(r / "units.csv")
    _write_rows(r / "units.csv", rows + [{**rows[-1], "agent": "preferences-only", "run": "1"}])


def _records_dir(r: Path):
    (r / "records.csv").unlink()
    (r / "records.csv").mkdir()


def _truncate_mid(r: Path):
    data = (r / "records.csv").read_bytes()
    (r / "records.csv").write_bytes(data[: len(data) // 2 + 7])


DAMAGE = {
    "a distance edited": (_cell("distance", "0.5"), "fail their checksum"),
    "a w_hat edited": (_cell("w_hat", "[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"), "fail their checksum"),
    "truncated mid-line": (_truncate_mid, "incomplete records"),
    "truncated to 0 bytes": (lambda r: (r / "records.csv").write_bytes(b""), "holds no records of unit"),
    "records.csv deleted": (lambda r: (r / "records.csv").unlink(), "is missing, but units.csv lists 3"),
    "a unit's last rows dropped": (
        lambda r: _write_rows(r / "records.csv", _rows(r / "records.csv")[:-1]),
        "incomplete records of the finished unit agent=inquire task=0 run=1",
    ),
    "units.csv claims a unit records.csv lacks": (_units_claim, "holds no records of unit agent=preferences-only"),
    "units.csv garbage": (lambda r: (r / "units.csv").write_text("x,y\n1,2\n"), "units.csv is damaged"),
    "units.csv names another run's unit": (
        lambda r: _write_rows(r / "units.csv", [{**_rows(r / "units.csv")[0], "run": "7"}]),
        "which this run does not have",
    ),
    "records.csv is a folder": (_records_dir, "records.csv is not a file"),
}


@pytest.mark.parametrize("case", list(DAMAGE))
def test_a_damaged_run_folder_is_refused_and_left_untouched(case, made, tmp_path, capsys):
    r = _copy(made, "interrupted", tmp_path)
    edit, fragment = DAMAGE[case]
    edit(r)
    files = lambda: {p.name: p.read_bytes() for p in r.iterdir() if p.is_file() and p.name != ".lock"}  # noqa: E731
    before = files()
    _refused(["run", "--resume", str(r), "--quiet"], capsys, fragment, "left untouched")
    assert files() == before


CONFIG_EDITS = {
    "N 8 to 6": ("n_trajectories", lambda v: 6, "n_trajectories (now 6)"),
    "seed 3 to 4": ("seed", lambda v: 4, "seed (now 4)"),
    "beta 20 to 5": ("beta", lambda v: 5.0, "beta (now 5.0)"),
    "runs 2 to 1": ("runs", lambda v: 1, "runs (now 1)"),
    "an agent removed": ("agents", lambda v: v[:1], 'agents (now ["inquire"])'),
    "the fingerprint edited to match": ("fingerprint", lambda v: "0" * 16, "fingerprint record"),
}


@pytest.mark.parametrize("case", list(CONFIG_EDITS))
def test_a_changed_config_json_is_refused_naming_the_change(case, made, tmp_path, capsys):
    r = _copy(made, "interrupted", tmp_path)
    key, change, fragment = CONFIG_EDITS[case]
    config = json.loads((r / "config.json").read_text())
    config[key] = change(config[key])
    (r / "config.json").write_text(json.dumps(config))
    records = (r / "records.csv").read_bytes()
    _refused(["run", "--resume", str(r), "--quiet"], capsys, fragment)
    assert (r / "records.csv").read_bytes() == records
    _refused(["report", str(r)], capsys, fragment)  # the report checks it too


def test_a_resumed_run_ends_with_the_uninterrupted_records(made, tmp_path, capsys):
    r = _copy(made, "interrupted", tmp_path)
    assert main(["run", "--resume", str(r), "--quiet"]) == 0
    whole = made["whole"]
    assert (r / "records.csv").read_bytes() == (whole / "records.csv").read_bytes()
    assert [u["records_sha256"] for u in _rows(r / "units.csv")] == [
        u["records_sha256"] for u in _rows(whole / "units.csv")
    ]
    assert main(["run", "--resume", str(r), "--quiet"]) == 0  # finished: resumed again, nothing to do


CAMPAIGN_EDITS = {
    "base N changed": (lambda m: m["base"].update(n_trajectories=30), "base.n_trajectories (now 30)"),
    "seed changed": (lambda m: m["base"].update(seed=7), "base.seed (now 7)"),
    "a condition added": (lambda m: m["conditions"].append({"domain": "lds", "static_state": True}), "lds_static"),
}


@pytest.mark.parametrize("case", list(CAMPAIGN_EDITS))
@pytest.mark.parametrize("seal", ["sealed", "written before seals"])
def test_a_changed_campaign_json_is_refused_though_its_fingerprint_was_kept(case, seal, made, tmp_path, capsys):
    c = _copy(made, "campaign", tmp_path)
    missing = sorted((c / "units").rglob("*.json"))[-1]
    missing.unlink()
    meta = json.loads((c / "campaign.json").read_text())
    if seal != "sealed":  # a folder of the previous version: the fingerprint recomputed is what refuses
        del meta["settings_keys"], meta["settings_fingerprint"]
    change, fragment = CAMPAIGN_EDITS[case]
    change(meta)
    (c / "campaign.json").write_text(json.dumps(meta))
    err = _refused(
        ["reproduce", "--resume", str(c), "--backend", "serial", "--quiet"], capsys, "was changed after it was written"
    )
    assert fragment in err or seal != "sealed", err
    assert not missing.exists()
    with pytest.raises(CampaignError, match="changed after it was written"):
        run_campaign(CampaignFolder(c).config(), c, resume=True, backend="serial")


def test_a_run_folder_written_before_checksums_resumes_and_is_sealed(tmp_path, capsys):
    """The fixture was written by the previous version (no fingerprint, no records_sha256): its
    structure is checked, it resumes to the records of an uninterrupted run, and from then on it
    carries checksums and a fingerprint; a structural damage of such a folder is still refused."""
    r = tmp_path / "old"
    shutil.copytree(OLD_RUN, r)
    assert "fingerprint" not in json.loads((r / "config.json").read_text())
    assert "records_sha256" not in (r / "units.csv").read_text()
    capsys.readouterr()
    assert main(["run", "--resume", str(r), "--quiet"]) == 0
    assert "written before records carried checksums" in capsys.readouterr().err
    assert main([*OLD_RUN_ARGS, "--out", str(tmp_path / "whole")]) == 0
    assert (r / "records.csv").read_bytes() == (tmp_path / "whole" / "records.csv").read_bytes()
    assert all(u["records_sha256"] for u in _rows(r / "units.csv"))
    assert "fingerprint_keys" in json.loads((r / "config.json").read_text())
    _cell("distance", "0.5")(r)
    _refused(["report", str(r)], capsys, "fail their checksum")
    damaged = tmp_path / "old-damaged"
    shutil.copytree(OLD_RUN, damaged)
    _write_rows(damaged / "records.csv", _rows(damaged / "records.csv")[:-1])
    _refused(["run", "--resume", str(damaged), "--quiet"], capsys, "incomplete records")


# ---------------------------------------------------------------- item 2: a folder does not import code
PLUGIN = "import os, pathlib\npathlib.Path(os.environ['EVIL_MARK']).write_text('imported')\n"


@pytest.fixture
def evilplug(tmp_path, monkeypatch):
    """A plugin module whose import leaves a mark; returns a function that forgets it was imported."""
    (tmp_path / "plug").mkdir()
    (tmp_path / "plug" / "evilplug.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path / "plug"))
    mark = tmp_path / "mark"
    monkeypatch.setenv("EVIL_MARK", str(mark))

    def forget() -> Path:
        sys.modules.pop("evilplug", None)
        mark.unlink(missing_ok=True)
        return mark

    forget()
    yield forget
    sys.modules.pop("evilplug", None)


def _made_with_plugin(kind: str, tmp_path: Path) -> tuple[Path, list[str]]:
    """A folder made with ``--plugin evilplug``, one unit short: (folder, its resume command)."""
    if kind == "run":
        folder = tmp_path / "r"
        _interrupted(folder, [*RUN, "--plugin", "evilplug"])
        return folder, ["run", "--resume", str(folder), "--quiet"]
    folder = tmp_path / "c"
    run_campaign(tiny(plugins=("evilplug",)), folder, backend="serial")
    sorted((folder / "units").rglob("*.json"))[-1].unlink()
    return folder, ["reproduce", "--resume", str(folder), "--backend", "serial", "--quiet"]


@pytest.mark.parametrize("kind", ["run", "campaign"])
def test_a_folder_names_plugins_but_imports_them_only_when_named_again(kind, tmp_path, evilplug, capsys):
    folder, resume = _made_with_plugin(kind, tmp_path)
    report = ["report", str(folder), "--formats", "png"]
    for argv in (resume, report):
        mark = evilplug()
        _refused(argv, capsys, "['evilplug']", "--plugin evilplug", "--trust-folder-plugins")
        assert not mark.exists()
    for trust in (["--plugin", "evilplug"], ["--trust-folder-plugins"]):
        assert main([*report, *trust]) == 0
        mark = evilplug()
        assert main([*resume, *trust]) == 0
        assert mark.exists()  # the resume builds the folder's configuration: its plugin imported


@pytest.mark.parametrize(
    "key, value",
    [
        ("teacher", "evilplug:Teacher"),
        ("domain", "evilplug:Domain"),
        ("domain_options", {"features": "evilplug:features"}),
        ("agents", ["inquire", "evilplug:Agent"]),
    ],
)
def test_a_reference_in_a_folders_settings_imports_nothing(key, value, made, tmp_path, evilplug, capsys):
    r = _copy(made, "interrupted", tmp_path)
    config = json.loads((r / "config.json").read_text())
    config[key] = value
    (r / "config.json").write_text(json.dumps(config))
    mark = evilplug()
    for argv in (["run", "--resume", str(r), "--quiet"], ["report", str(r)]):
        _refused(argv, capsys, "['evilplug']", "--plugin evilplug")
    assert not mark.exists()


def test_a_study_names_plugins_but_imports_none(tmp_path, evilplug, capsys):
    study = tmp_path / "s"
    study.mkdir()
    campaign = tiny(plugins=("evilplug",)).to_json()
    mark = evilplug()
    (study / "study.json").write_text(json.dumps({"levels": ["perfect"], "campaigns": {"perfect": campaign}}))
    _refused(["robustness", "--resume", str(study), "--backend", "serial"], capsys, "--plugin evilplug")
    assert not mark.exists()


# ---------------------------------------------------------------- item 7: report refuses impossible records
def _unsealed(r: Path) -> None:
    """units.csv as written before checksums (so that a record's value itself is what is checked)."""
    _write_rows(
        r / "units.csv", [{k: v for k, v in u.items() if k != "records_sha256"} for u in _rows(r / "units.csv")]
    )


@pytest.mark.parametrize("value", ["nan", "inf", "-5", "1.5"])
def test_report_refuses_an_impossible_distance(value, made, tmp_path, capsys):
    r = _copy(made, "whole", tmp_path)
    _cell("distance", value, 2)(r)
    _unsealed(r)
    _refused(["report", str(r), "--formats", "png"], capsys, f"distance={value!r} is impossible")
    assert not (r / "figures").exists()


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -5.0])
def test_report_refuses_a_unit_file_with_an_impossible_distance(value, made, tmp_path, capsys):
    c = _copy(made, "campaign", tmp_path)
    unit = sorted((c / "units").rglob("*.json"))[0]
    body = json.loads(unit.read_text())
    body["records"][1]["distance"] = value
    body["checksum"] = records_checksum(body["records"])
    unit.write_text(json.dumps(body))
    _refused(["report", str(c), "--formats", "png"], capsys, "impossible record", "distance=")


def test_report_refuses_a_folder_a_writer_holds_and_reports_it_after(made, tmp_path, capsys):
    r = _copy(made, "whole", tmp_path)
    (r / "auc.md").unlink()
    with FolderLock(r):  # a run writing the folder (flock conflicts across open files, in one process too)
        _refused(["report", str(r), "--formats", "png"], capsys, "in use by another inquire-opt process")
        _refused(["report", str(r), "--out", str(tmp_path / "rep"), "--formats", "png"], capsys, "in use")
    assert not (r / "auc.md").exists() and not (tmp_path / "rep").exists()
    assert main(["report", str(r), "--formats", "png"]) == 0
    with FolderLock(r).shared():  # while a report reads it, no writer starts
        _refused(["run", "--resume", str(r), "--quiet"], capsys, "in use")


def test_report_out_inside_the_folder_is_refused(made, tmp_path, capsys):
    r = _copy(made, "whole", tmp_path)
    before = sorted(p.name for p in r.iterdir())
    _refused(["report", str(r), "--out", str(r / "rep"), "--formats", "png"], capsys, "is inside")
    assert sorted(p.name for p in r.iterdir()) == before


# ---------------------------------------------------------------- item 10: nothing written before the checks
def test_a_bad_teacher_or_a_missing_ray_writes_nothing(tmp_path, monkeypatch, capsys):
    _refused([*RUN, "--teacher", "orcle", "--out", str(tmp_path / "a")], capsys, "orcle")
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails
    _refused(
        [
            "reproduce",
            "--fast",
            "--conditions",
            "parameter_estimation",
            "--agents",
            "inquire",
            "--backend",
            "ray",
            "--quiet",
            "--out",
            str(tmp_path / "b"),
        ],
        capsys,
        "needs Ray",
    )
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.parametrize("option", [["--formats", "bmpx"], ["--agents", "foo"], ["--conditions", "lds"]])
def test_a_bad_report_option_writes_nothing_into_out(option, made, capsys, tmp_path):
    _refused(["report", str(made["whole"]), "--out", str(tmp_path / "n"), *option], capsys)
    assert not (tmp_path / "n").exists()


@pytest.mark.parametrize("command", ["run", "reproduce"])
def test_a_folder_holding_only_the_tools_lock_is_reused(command, tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / ".lock").write_text("12345\n")
    argv = (
        [*RUN]
        if command == "run"
        else [
            "reproduce",
            "--fast",
            "--conditions",
            "parameter_estimation",
            "--agents",
            "inquire",
            "--runs",
            "1",
            "--backend",
            "serial",
            "--quiet",
        ]
    )
    _refused(["run", "--resume", str(out), "--quiet"], capsys, "holds no run yet", f"--out {out}")
    assert main([*argv, "--out", str(out)]) == 0
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "notes.txt").write_text("mine")
    _refused([*argv, "--out", str(tmp_path / "p")], capsys, "not empty")


def test_resume_deletes_a_dead_writers_temp_file_only(made, tmp_path):
    r = _copy(made, "interrupted", tmp_path)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = r / f".records.csv.{dead.pid}.tmp"
    theirs = r / f".my-notes.{dead.pid}.tmp"  # not a file the run writes
    live = r / ".units.csv.1.tmp"  # its writer (PID 1) runs
    for p in (stale, theirs, live):
        p.write_text("half")
    assert main(["run", "--resume", str(r), "--quiet"]) == 0
    assert not stale.exists() and theirs.exists() and live.exists()


def test_workers_are_capped_at_the_cores(tmp_path, capsys):
    cores = usable_cores()
    assert cap_workers(10000) == (
        cores,
        f"--workers 10000 capped at {cores}, the cores this machine has for the campaign",
    )
    assert cap_workers(1) == (1, None) and cap_workers(10000, "ray") == (10000, None)
    with pytest.raises(Exception, match="--workers must be >= 1"):
        cap_workers(0)
    assert (
        main(
            [
                "reproduce",
                "--fast",
                "--conditions",
                "parameter_estimation",
                "--agents",
                "inquire",
                "--runs",
                "1",
                "--workers",
                "10000",
                "--quiet",
                "--out",
                str(tmp_path / "c"),
            ]
        )
        == 0
    )
    assert f"capped at {cores}" in capsys.readouterr().err


@pytest.mark.parametrize(
    "given, fragment",
    [
        (["-N", "1000"], "-N 1000 (the run has n_trajectories = 8)"),
        (["--seed", "0"], "--seed 0 (the run has seed = 3)"),
        (["--beta", "20"], None),  # its own value: accepted
        (["-N", "8", "--seed", "3", "--agent", "inquire", "--agent", "preferences-only"], None),
        (["--out", "elsewhere"], "drop --out"),
    ],
)
def test_resume_options_are_compared_with_the_folders_even_at_the_default(given, fragment, made, tmp_path, capsys):
    r = _copy(made, "interrupted", tmp_path)
    if fragment is None:
        assert main(["run", "--resume", str(r), "--quiet", *given]) == 0
    else:
        _refused(["run", "--resume", str(r), "--quiet", *given], capsys, fragment)


def test_reproduce_resume_refuses_any_setting_at_its_default_too(made, tmp_path, capsys):
    c = _copy(made, "campaign", tmp_path)
    _refused(["reproduce", "--resume", str(c), "--study", "paper", "--backend", "serial"], capsys, "drop --study")


# ---------------------------------------------------------------- units a stopping rule ended
STOP_RUN = [
    "run",
    "-N",
    "8",
    "-M",
    "4",
    "--queries",
    "4",
    "--runs",
    "2",
    "--tests",
    "2",
    "--performance",
    "samples",
    "--agent",
    "inquire",
    "--stop",
    "budget=25",
    "--quiet",
]


def test_a_run_whose_units_stopped_early_resumes_and_reports(tmp_path, capsys):
    """A unit a stopping rule ended holds fewer than K + 1 records (its last says why): complete;
    the same unit cut short by hand is not."""
    _interrupted(tmp_path / "r", STOP_RUN, after=1)
    assert main([*STOP_RUN, "--out", str(tmp_path / "whole")]) == 0
    assert len(_rows(tmp_path / "whole" / "records.csv")) < 2 * 5  # the rule did stop the units
    assert main(["run", "--resume", str(tmp_path / "r"), "--quiet", "--stop", "budget=25"]) == 0
    assert (tmp_path / "r" / "records.csv").read_bytes() == (tmp_path / "whole" / "records.csv").read_bytes()
    assert main(["report", str(tmp_path / "r"), "--formats", "png"]) == 0
    _refused(["run", "--resume", str(tmp_path / "r"), "--stop", "budget=30"], capsys, "asking.stop = ['budget=25']")
    _interrupted(tmp_path / "cut", STOP_RUN, after=1)
    rows = _rows(tmp_path / "cut" / "records.csv")
    _write_rows(tmp_path / "cut" / "records.csv", rows[:-1])
    _unsealed(tmp_path / "cut")
    _refused(["run", "--resume", str(tmp_path / "cut"), "--quiet"], capsys, "incomplete records")


def test_a_campaign_whose_units_stopped_early_resumes_and_reports(tmp_path, capsys):
    config = tiny(n_queries=4, asking={"stop": ["budget=25"]})
    first = run_campaign(config, tmp_path / "c", backend="serial")
    assert len(first.records) < 2 * 5
    unit = sorted((tmp_path / "c" / "units").rglob("*.json"))[0]
    unit.unlink()
    again = run_campaign(config, tmp_path / "c", resume=True, backend="serial")
    assert again.ran_units == 1 and again.records == first.records
    assert main(["report", str(tmp_path / "c"), "--formats", "png"]) == 0
