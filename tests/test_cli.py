import csv
import json
import subprocess
import sys

import pytest

from inquire_opt.cli import build_parser, main

SMALL = ["-N", "30", "-M", "10", "--queries", "3", "--runs", "2", "--tests", "2", "--quiet"]


def test_run_writes_folder_and_prints_auc_table(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--domain", "parameter-estimation", *SMALL, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| inquire |" in printed and "| binary-only |" in printed
    # intended change: a run of another scale shows no paper value, and says why
    assert "2.98" not in printed and "K = 3 (paper 20), N = 30 (paper 1000)" in printed
    config = json.loads((out / "config.json").read_text())
    assert config["status"] == "finished" and config["n_trajectories"] == 30 and config["runs"] == 2
    with open(out / "records.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 * 2 * 4
    assert {r["agent"] for r in rows} == {"inquire", "preferences-only", "corrections-only", "binary-only"}
    assert (out / "auc.md").read_text().startswith("| agent |")
    with open(out / "auc.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 4 * 3


def test_same_seed_same_records_through_the_cli(tmp_path):
    for name in ("a", "b"):
        assert main(["run", *SMALL, "--agent", "binary-only", "--seed", "9", "--out", str(tmp_path / name)]) == 0
    assert (tmp_path / "a" / "records.csv").read_text() == (tmp_path / "b" / "records.csv").read_text()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--costs", "binary=1"], "> 1"),
        (["--costs", "binary=0.5"], "> 1"),
        (["--costs", "binry=3"], "Did you mean 'binary'"),
        (["-N", "1"], "N"),
        (["-M", "0"], "M"),
        (["--domain", "parameter-estimaton"], "Did you mean 'parameter-estimation'"),
        (["--agent", "inquier"], "Did you mean 'inquire'"),
        (["--agent", "demo-only"], "does not offer"),
        (["--static-state"], "no state"),
        (["--solver", "ipopts"], "Did you mean 'ipopt'"),
        (["--belief", "metropolis-hastings"], "Did you mean 'metropolis'"),
    ],
)
def test_bad_input_exits_2_with_message_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    assert main(["run", *SMALL, *args, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_existing_nonempty_folder_is_not_overwritten(tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("mine")
    assert main(["run", *SMALL, "--out", str(tmp_path)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "mine"


def test_help_explains_every_option():
    text = build_parser()._subparsers._group_actions[0].choices["run"].format_help()
    for option in [
        "--domain",
        "--agent",
        "--trajectories",
        "-N",
        "--weights",
        "-M",
        "--queries",
        "--runs",
        "--tasks",
        "--tests",
        "--beta",
        "--costs",
        "--seed",
        "--out",
        "--static-state",
    ]:
        assert option in text
    assert "parameter-estimation" in text and "corrections-only" in text


def test_console_script_entry_point_runs():
    done = subprocess.run([sys.executable, "-m", "inquire_opt.cli", "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and "run" in done.stdout


def test_solver_and_belief_are_chosen_by_name(tmp_path):
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                *SMALL,
                "--agent",
                "corrections-only",
                "--solver",
                "ipopt",
                "--belief",
                "metropolis",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    config = json.loads((out / "config.json").read_text())
    assert config["solver"] == "ipopt" and config["belief"] == "metropolis"
    with open(out / "records.csv", newline="") as fh:
        statuses = {r["estimate_status"] for r in csv.DictReader(fh) if r["query"] != "0"}
    assert statuses == {"optimal"}


def test_progress_in_a_log_prints_deciles_and_time_ticks():
    import io as _io

    from inquire_opt.running.progress import Progress

    stream = _io.StringIO()
    progress = Progress(100, "q", stream=stream, interval=1e9)
    for _ in range(100):
        progress.advance()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11 and lines[-1].startswith("q 100/100")
    ticking = _io.StringIO()
    progress = Progress(1000, "q", stream=ticking, interval=0.0)
    progress.advance()
    progress.advance()
    assert len(ticking.getvalue().splitlines()) == 2  # no decile changed, but the interval passed


def test_run_with_volume_removal_and_random_acquisition(tmp_path):
    gains = {}
    for acq in ("volume-removal", "random"):
        out = tmp_path / acq
        assert (
            main(
                [
                    "run",
                    *SMALL,
                    "--agent",
                    "preferences-only",
                    "--acquisition",
                    acq,
                    "--performance",
                    "samples",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        assert json.loads((out / "config.json").read_text())["acquisition"] == acq
        with open(out / "records.csv", newline="") as fh:
            gains[acq] = [float(r["gain"]) for r in csv.DictReader(fh) if r["query"] != "0"]
    # volume removal of a two-answer query is 2 P (1 - P) <= 1/2; random scores are uniform in [0, 1)
    assert all(0 < g <= 0.5 for g in gains["volume-removal"])
    assert all(0 <= g < 1 for g in gains["random"]) and gains["random"] != gains["volume-removal"]


def test_unknown_acquisition_is_refused_before_anything_is_written(tmp_path, capsys):
    assert main(["run", *SMALL, "--acquisition", "volume-remov", "--out", str(tmp_path / "x")]) == 2
    assert "volume-removal" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_reproduce_with_optimal_demonstrations(tmp_path):
    """--optimal-demonstrations: the oracle demonstrates the optimiser's trajectory and every
    agent scores a demonstration against its neighbourhood too; recorded in campaign.json."""
    import json

    out = tmp_path / "opt"
    assert (
        main(
            [
                "reproduce",
                "--fast",
                "--optimal-demonstrations",
                "--conditions",
                "lds_static",
                "--agents",
                "inquire,demo-only",
                "--runs",
                "1",
                "--workers",
                "1",
                "--backend",
                "serial",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["name"] == "paper-fast-optimal" and meta["base"]["teacher_options"] == {"demonstration": "optimal"}
    assert meta["base"]["agent_options"]["demo-only"] == {"demonstration_contrast": "both"}
    assert (out / "auc.md").is_file()


def test_run_reports_the_chosen_estimate(tmp_path):
    """--estimate fit reports the fit's distance; both estimates are in every record."""
    import csv

    for estimate in ("mean", "fit"):
        out = tmp_path / estimate
        assert (
            main(
                [
                    "run",
                    "--domain",
                    "parameter-estimation",
                    "-N",
                    "20",
                    "-M",
                    "8",
                    "--queries",
                    "3",
                    "--runs",
                    "1",
                    "--tests",
                    "1",
                    "--estimate",
                    estimate,
                    "--out",
                    str(out),
                    "--quiet",
                ]
            )
            == 0
        )
        with open(out / "records.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert all(r["distance"] == r[f"distance_{estimate}"] for r in rows)
    with pytest.raises(SystemExit):  # argparse refuses an unknown choice
        main(["run", "--estimate", "median", "--out", str(tmp_path / "bad")])
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize(
    "text, name",
    [
        ("lds", "lds"),
        ("mylab:Reach", "mylab-Reach"),
        ("pkg.mod:Env v2", "pkg.mod-Env-v2"),
        ("reproduce-fast", "reproduce-fast"),
        ("a/b\\c", "a-b-c"),
        (":lead.", "lead"),
        ("..", "run"),
        ("Zürich", "Z-rich"),
    ],
)
def test_portable_name_keeps_letters_digits_dash_underscore_dot(text, name):
    from inquire_opt.running.run_folder import portable_name

    assert portable_name(text) == name


def test_default_run_folder_name_is_portable_and_a_folder_named_with_a_colon_still_resumes(tmp_path, monkeypatch):
    """``run`` without ``--out`` on a domain given by reference writes ``runs/pkg.mod-Name-TIMESTAMP``
    (no colon); a folder an earlier version named ``runs/pkg.mod:Name-TIMESTAMP`` is resumed by its path
    and ends with the records of an uninterrupted run."""
    import re

    from inquire_opt.cli import commands

    monkeypatch.chdir(tmp_path)
    ref = "inquire_opt.domains.lds:LinearDynamicalSystem"
    argv = [
        "run",
        "--domain",
        ref,
        "--agent",
        "inquire",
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
        "--quiet",
    ]
    real, count = commands.run_unit, [0]

    def interrupted_after_one(*args, **kwargs):
        count[0] += 1
        if count[0] > 1:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(commands, "run_unit", interrupted_after_one)
    assert main(argv) == 130
    (made,) = (tmp_path / "runs").iterdir()
    assert re.fullmatch(r"inquire_opt\.domains\.lds-LinearDynamicalSystem-\d{8}-\d{6}", made.name), made.name
    old = made.rename(made.with_name(f"{ref}-20250101-000000"))  # the name an earlier version gave it
    monkeypatch.setattr(commands, "run_unit", real)
    assert main(["run", "--resume", str(old), "--quiet"]) == 0
    assert main([*argv, "--out", str(tmp_path / "whole")]) == 0
    assert (old / "records.csv").read_bytes() == (tmp_path / "whole" / "records.csv").read_bytes()
    assert main(["report", str(old), "--formats", "png"]) == 0 and (old / "auc.md").is_file()
