"""Issue 29, items 4, 5 and 8, and the stop column's checksum: options refused against one schema
per plugin before any work starts (unknown keys listing the known ones, wrong kinds, sizes out of
range), the Python API's arguments checked with what was expected, numerics refused clearly where
they would overflow, and a run folder's ``stop`` column covered by its checksums (old folders
still verified)."""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

import inquire_opt as io
import inquire_opt.cli.commands as commands
from inquire_opt._io import csv_text, read_csv
from inquire_opt._validate import MAX_BETA, port_number, read_bounded, sqlite_path
from inquire_opt.cli import main
from inquire_opt.core.options import Option, check_options, defaults_schema, options_schema
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.weight_solvers import SOLVERS
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.executors import cap_workers
from inquire_opt.running.experiment import run_experiment, run_unit
from inquire_opt.running.integrity import rows_checksum
from inquire_opt.running.run_folder import CHECKSUM_V2, _covered_v1

HAS_CASADI = SOLVERS.get("ipopt").available()
TINY = ["-N", "8", "-M", "4", "--queries", "2", "--runs", "1", "--tests", "2", "--quiet"]


def _refused_cli(argv, capsys, tmp_path, *fragments) -> str:
    capsys.readouterr()
    out = tmp_path / "out"
    code = main([*argv, "--out", str(out)] if "--out" not in argv else argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("inquire-opt: error: ") and err.strip().count("\n") == 0, err
    assert "Traceback" not in err and all(f in err for f in fragments), err
    assert not out.exists()  # refused before anything was written
    return err


# ------------------------------------------------------------------ item 4: options
CLI_REFUSED = {
    "unknown domain option": (
        ["run", "--domain", "pizza", "--domain-option", "foo=1"],
        ("unknown option(s) ['foo'] for domain 'pizza'", "known: max_boxes, max_toppings"),
    ),
    "unknown teacher option": (
        ["run", "--teacher-option", "foo=3"],
        ("unknown option(s) ['foo'] for teacher 'oracle'", "known: alpha"),
    ),
    "unknown belief option": (["run", "--belief", "metropolis", "--belief-option", "nope=1"], ("nope", "metropolis")),
    "radius=abc": (
        ["run", "--domain", "pizza", "--domain-option", "radius=abc"],
        ("domain 'pizza' option radius must be a finite number", "'abc'"),
    ),
    "x0_low=abc": (["run", "--domain", "lds", "--domain-option", "x0_low=abc"], ("lds", "x0_low", "'abc'")),
    "target_accept=abc": (
        ["run", "--belief", "metropolis", "--belief-option", "target_accept=abc"],
        ("belief sampler 'metropolis' option target_accept",),
    ),
    "initial_scale=abc": (
        ["run", "--belief", "metropolis", "--belief-option", "initial_scale=abc"],
        ("initial_scale",),
    ),
    "max_toppings=1e9": (
        ["run", "--domain", "pizza", "--domain-option", "max_toppings=1000000000"],
        ("max_toppings must be an integer in [1, 1000]",),
    ),
    "hold=1e6": (
        ["run", "--domain", "lds", "--domain-option", "hold=1000000"],
        ("hold must be an integer in [1, 1000]",),
    ),
    "--tests huge": (["run", "--tests", "1000000000000"], ("test state(s) needs about", "test sets")),
    "@/dev/zero": (["run", "--domain-option", "@/dev/zero"], ("/dev/zero is not a regular file",)),
    "--costs a type twice": (["run", "--costs", "preference=3,preference=4"], ("names preference more than once",)),
    "--costs @/dev/zero": (["run", "--costs", "@/dev/zero"], ("not a regular file",)),
    "--out ''": (["run", "--out", ""], ("--out is empty",)),
    "noisy: with a trailing colon": (
        ["run", "--teacher", "noisy:"],
        ("unknown teacher 'noisy:'", "Did you mean 'noisy'"),
    ),
    "--workers 0": (["reproduce", "--fast", "--workers", "0"], ("--workers must be an integer >= 1",)),
    "reproduce --out ''": (["reproduce", "--fast", "--out", ""], ("--out is empty",)),
}


@pytest.mark.parametrize("case", list(CLI_REFUSED))
def test_a_bad_option_is_refused_before_any_work(case, capsys, tmp_path):
    argv, fragments = CLI_REFUSED[case]
    argv = [argv[0], *TINY, *argv[1:]] if argv[0] == "run" else argv
    _refused_cli(argv, capsys, tmp_path, *fragments)


def test_duplicate_keys_in_an_options_or_costs_file_are_refused(capsys, tmp_path):
    twice = tmp_path / "twice.json"
    twice.write_text('{"preference": 3, "preference": 4}')
    _refused_cli(["run", *TINY, "--costs", f"@{twice}"], capsys, tmp_path, "'preference' are given twice")
    twice.write_text('{"radius": 10, "radius": 12}')
    _refused_cli(
        ["run", *TINY, "--domain", "pizza", "--domain-option", f"@{twice}"], capsys, tmp_path, "'radius' is given twice"
    )
    big = tmp_path / "big.json"
    big.write_text('{"radius": 10, "pad": "' + "x" * (1 << 20) + '"}')
    _refused_cli(["run", *TINY, "--domain-option", f"@{big}"], capsys, tmp_path, "more than 1.05 MB")


@pytest.mark.parametrize("text", ["", ",", " , "])
def test_report_refuses_an_empty_formats_list_before_writing(text, capsys, tmp_path):
    src = tmp_path / "src"
    assert main(["run", *TINY, "--agent", "preferences-only", "--out", str(src)]) == 0
    capsys.readouterr()
    assert main(["report", str(src), "--formats", text, "--out", str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err
    assert "--formats is empty" in err and "Traceback" not in err and not (tmp_path / "rep").exists()


@pytest.mark.skipif(not HAS_CASADI, reason="casadi not installed")
@pytest.mark.parametrize(
    "options, fragment", [('{"bogus_opt": 1}', "IPOPT has no such option"), ('{"tol": "abc"}', "wrong type")]
)
def test_an_unknown_or_mistyped_ipopt_option_is_refused_before_any_fit(options, fragment, capsys, tmp_path):
    _refused_cli(
        ["run", *TINY, "--solver", "ipopt", "--solver-option", f"ipopt_options={options}"],
        capsys,
        tmp_path,
        "ipopt_options.",
        fragment,
    )


def test_workers_are_capped_with_a_message():
    workers, note = cap_workers(10000, "local")
    assert 1 <= workers < 10000 and "10000" in note


@pytest.mark.parametrize(
    "value, ok", [("0", 0), ("8080", 8080), (65535, 65535), ("-1", None), ("99999", None), ("abc", None), (True, None)]
)
def test_port_numbers_are_checked(value, ok):
    if ok is None:
        with pytest.raises(ConfigurationError, match="0 .. 65535"):
            port_number(value)
    else:
        assert port_number(value) == ok


def test_study_database_paths_are_checked(tmp_path):
    with pytest.raises(ConfigurationError, match="is a directory"):
        sqlite_path(tmp_path)
    text = tmp_path / "notes.txt"
    text.write_text("not a database")
    with pytest.raises(ConfigurationError, match="not an SQLite database"):
        sqlite_path(text)
    with pytest.raises(ConfigurationError, match="empty"):
        sqlite_path("")
    db = tmp_path / "study.sqlite"
    sqlite3.connect(db).execute("create table t (x)").connection.close()
    assert sqlite_path(db) == str(db) and sqlite_path(tmp_path / "new.sqlite")


def test_a_schema_is_derived_from_a_constructor_and_its_declared_ranges():
    class Toy:
        option_ranges = {"size": (1, 10), "mode": ("a", "b")}

        def __init__(self, size: int = 2, scale: float = 1.0, mode: str = "a", extra: dict | None = None) -> None:
            pass

    schema = options_schema(Toy)
    assert [(o.name, o.kind) for o in schema.values()] == [
        ("size", "int"),
        ("scale", "number"),
        ("mode", "text"),
        ("extra", "mapping"),
    ]
    assert schema["extra"].optional and schema["size"].high == 10 and schema["mode"].choices == ("a", "b")
    check_options("toy", schema, {"size": 3, "scale": 2, "mode": "b", "extra": None})
    for bad, fragment in (
        ({"size": 11}, "in [1, 10]"),
        ({"size": 2.5}, "an integer"),
        ({"scale": math.inf}, "finite"),
        ({"scale": "x"}, "finite number"),
        ({"mode": "c"}, "one of a, b"),
        ({"nope": 1}, "known: extra"),
        (["size"], "mapping"),
    ):
        with pytest.raises(ConfigurationError, match=fragment.replace("[", r"\[")):
            check_options("toy", schema, bad)

    class Open:
        def __init__(self, **options):
            pass

    assert options_schema(Open) is None and check_options("open", None, {"anything": 1}) == {"anything": 1}
    assert defaults_schema({"tol": 1e-3, "name": "x", "any": None})["any"].kind == "any"
    assert Option("n", "number", high=math.inf).describe() == "a number in [-inf, inf]"


def test_read_bounded_reads_a_small_file_only(tmp_path):
    small = tmp_path / "o.json"
    small.write_text('{"a": 1}')
    assert read_bounded(str(small), "x") == '{"a": 1}'
    with pytest.raises(ConfigurationError, match="directory"):
        read_bounded(str(tmp_path), "x")
    with pytest.raises(ConfigurationError, match="cannot read"):
        read_bounded(str(tmp_path / "missing.json"), "x")


# ------------------------------------------------------------------ item 5: the Python API
def _small(**kw) -> ExperimentConfig:
    return ExperimentConfig(
        **{
            "n_trajectories": 8,
            "n_weights": 4,
            "n_queries": 1,
            "runs": 1,
            "n_test_states": 1,
            "agents": ("preferences-only",),
            **kw,
        }
    )


API_REFUSED = {
    "costs as a list": (lambda: _small(costs=[20, 10]).resolve(), "costs must be a JSON object"),
    "costs as a string": (lambda: _small(costs="paper").resolve(), "a mapping interaction type -> cost"),
    "domain_options as a list": (
        lambda: _small(domain="pizza", domain_options=["radius", 10]).resolve(),
        "domain_options must be a JSON object",
    ),
    "teacher_options=None": (lambda: _small(teacher_options=None).resolve(), "teacher_options must be"),
    "static_state='no'": (
        lambda: _small(domain="pizza", static_state="no").resolve(),
        "static_state must be true or false",
    ),
    "agents as names of numbers": (lambda: _small(agents=(1,)).resolve(), "a list of names"),
    "a non-callable on_query": (lambda: run_experiment(_small(), on_query=3), "on_query must be callable"),
    "a non-callable on_unit": (lambda: run_experiment(_small(), on_unit="print"), "on_unit must be callable"),
    "a dict for a config": (lambda: run_experiment({"domain": "pizza"}), "needs an ExperimentConfig, got dict"),
    "a dict for a unit": (lambda: run_unit(_small().resolve(), {"agent": "inquire"}), "needs a Unit"),
    "a dict for a campaign": (lambda: io.run_campaign({"conditions": []}, "x"), "needs a CampaignConfig"),
    "domain options by name, unknown": (lambda: io.make_domain("lds", hold_steps=3), "known: a_scale"),
}


@pytest.mark.parametrize("case", list(API_REFUSED))
def test_public_functions_check_their_arguments(case):
    call, fragment = API_REFUSED[case]
    with pytest.raises(ConfigurationError) as info:
        call()
    assert fragment in str(info.value)


@pytest.mark.parametrize("rng", [None, 3, np.random.RandomState(0)])
@pytest.mark.parametrize("method", ["reset", "select", "learn"])
def test_an_agent_needs_a_generator(rng, method):
    domain = io.make_domain("parameter-estimation")
    agent = io.make_agent("inquire", domain, sizes=io.SampleSizes(n_trajectories=8, n_weights=4))
    good = np.random.default_rng(0)
    agent.reset(good)
    call = {
        "reset": lambda: agent.reset(rng),
        "select": lambda: agent.select(None, rng),
        "learn": lambda: agent.learn(agent.select(None, good).query, 0, rng),
    }[method]
    with pytest.raises(ConfigurationError, match="must be a numpy.random.Generator"):
        call()


def test_a_good_config_still_runs_and_the_records_are_unchanged():
    records, _ = run_experiment(_small(seed=5))
    again, _ = run_experiment(_small(seed=5, costs=dict(io.paper.PAPER_COSTS)))
    assert [r["distance"] for r in records] == [r["distance"] for r in again]


# ------------------------------------------------------------------ item 8: numerics
NUMERICS = {
    "--beta 1e308": (["run", "--beta", "1e308"], ("beta", "[0, 1e+06]")),
    "--beta nan": (["run", "--beta", "nan"], ("beta",)),
    "pizza radius=1e300": (
        ["run", "--domain", "pizza", "--domain-option", "radius=1e300"],
        ("radius", "[0.001, 10000]"),
    ),
    "noisy:beta=1e308": (["run", "--teacher", "noisy:beta=1e308"], ("at most 1e+100 or inf",)),
    "epsilon to the Boltzmann model": (
        ["run", "--teacher", "noisy:model=boltzmann,epsilon=0.1"],
        ("epsilon does not apply to the boltzmann model",),
    ),
    "beta to the error model": (
        ["run", "--teacher", "noisy:model=error,beta=3"],
        ("beta does not apply to the error model",),
    ),
    "an inline option given again": (
        ["run", "--teacher", "noisy:beta=2", "--teacher-option", "beta=3"],
        ("beta (2 inline, 3 as an option) given twice",),
    ),
}


@pytest.mark.parametrize("case", list(NUMERICS))
def test_numerics_that_would_overflow_or_be_ignored_are_refused(case, capsys, tmp_path):
    argv, fragments = NUMERICS[case]
    _refused_cli([*argv, *TINY], capsys, tmp_path, *fragments)


@pytest.mark.parametrize("teacher", ["noisy:beta=1e9", "noisy:model=error,epsilon=0.2", "noisy:beta=inf"])
def test_large_but_stable_teacher_settings_still_run(teacher, capsys, tmp_path):
    with np.errstate(all="raise"):
        assert main(["run", *TINY, "--agent", "inquire", "--teacher", teacher, "--out", str(tmp_path / "o")]) == 0
    assert MAX_BETA == 1e6


# ------------------------------------------------------------------ the stop column's checksum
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
    "--agent",
    "inquire",
    "--stop",
    "budget=25",
    "--quiet",
]


def _rows(path: Path) -> list[dict]:
    return read_csv(path)


def _write_rows(path: Path, rows: list[dict]) -> None:
    path.write_text(csv_text(rows, list(rows[0])))


def _interrupted(out: Path) -> None:
    real, count = commands.run_unit, [0]

    def flaky(*args, **kwargs):
        count[0] += 1
        if count[0] > 1:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    commands.run_unit = flaky
    try:
        assert main([*STOP_RUN, "--out", str(out)]) == 130
    finally:
        commands.run_unit = real


def test_the_stop_column_is_covered_by_the_checksums(tmp_path, capsys):
    r = tmp_path / "r"
    _interrupted(r)
    units = _rows(r / "units.csv")
    assert all(u["records_sha256"].startswith(CHECKSUM_V2) for u in units)
    rows = _rows(r / "records.csv")
    last = max(i for i, row in enumerate(rows) if row.get("stop"))
    rows[last]["stop"] = "value" if rows[last]["stop"] != "value" else "kl"  # another rule ended it
    _write_rows(r / "records.csv", rows)
    capsys.readouterr()
    assert main(["run", "--resume", str(r), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "fail their checksum" in err and "Traceback" not in err


def test_a_folder_with_version_1_checksums_still_resumes(tmp_path, capsys):
    """A folder sealed before the stop column was covered (its checksums over the version-1
    columns, no prefix) is verified over those columns and resumes to the uninterrupted records."""
    r, whole = tmp_path / "r", tmp_path / "whole"
    _interrupted(r)
    rows = _rows(r / "records.csv")
    units = _rows(r / "units.csv")
    for u in units:
        mine = [row for row in rows if (row["agent"], row["task"], row["run"]) == (u["agent"], u["task"], u["run"])]
        u["records_sha256"] = rows_checksum(mine, _covered_v1)
    _write_rows(r / "units.csv", units)
    assert main(["run", "--resume", str(r), "--quiet"]) == 0
    assert main([*STOP_RUN, "--out", str(whole)]) == 0
    assert (r / "records.csv").read_bytes() == (whole / "records.csv").read_bytes()
