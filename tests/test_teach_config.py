"""The study file (``teach --config study.toml``), agents assigned between subjects, several
studies in one database, one server per database, and the serving options checked."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from collections import Counter

import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

from inquire_opt.errors import ConfigurationError
from inquire_opt.teach.config import read_study_file
from inquire_opt.teach.study import Store, assign_agent, study_config

STUDY = """
name = "pilot"
domain = "pizza"
agents = ["binary-only", "preferences-only", "inquire"]
assignment = "balanced"
sessions = 6
queries = 2
trajectories = 12
weights = 8
tests = 1
seed = 3
costs = {preference = 10, binary = 5}

[texts]
consent_file = "consent.txt"
instructions = "Put the topping where it looks best."
completion_code = "CODE-7"
hide_belief = true
"""


@pytest.fixture
def start(tmp_path, monkeypatch):
    """``inquire-opt teach ARGS`` in this process, serving nothing (uvicorn.run replaced)."""
    from inquire_opt.cli.parser import build_parser
    from inquire_opt.teach import cli as teach_cli

    served = []
    monkeypatch.setattr("uvicorn.run", lambda app, **kw: served.append(kw))
    parser = build_parser()

    def run(*args):
        return teach_cli.teach_command(parser.parse_args(["teach", "--db", str(tmp_path / "s.sqlite"), *args]))

    run.served = served
    return run


def _write(tmp_path, text=STUDY, name="study.toml"):
    (tmp_path / "consent.txt").write_text("I agree.\n", encoding="utf-8")
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_a_study_file_makes_the_study_and_a_rerun_adds_nothing(tmp_path, start, capsys):
    path = _write(tmp_path)
    assert start("--config", str(path)) == 0
    store = Store(tmp_path / "s.sqlite")
    config = store.study("pilot")
    assert (config.domain, config.n_queries, config.n_trajectories, config.n_weights, config.seed) == (
        "pizza",
        2,
        12,
        8,
        3,
    )
    assert config.costs["preference"] == 10 and config.agents == ("binary-only", "preferences-only", "inquire")
    assert store.texts("pilot") == {
        "consent": "I agree.",
        "instructions": "Put the topping where it looks best.",
        "completion_code": "CODE-7",
        "hide_belief": True,
        "practice": "auto",
    }
    sessions = store.sessions("pilot")
    assert len(sessions) == 6
    assert Counter(s.agent for s in sessions) == Counter({a: 2 for a in config.agents})  # balanced
    first = [(s.token, s.agent) for s in sessions]
    out = capsys.readouterr().out
    assert out.count("participant ") == 6 and "researcher view: http://127.0.0.1:8765/r/" in out
    assert start("--config", str(path)) == 0  # the same file: the same study, no new session
    assert [(s.token, s.agent) for s in store.sessions("pilot")] == first
    assert start("--config", str(path.parent / "study.toml")) == 0
    bigger = _write(tmp_path, STUDY.replace("sessions = 6", "sessions = 9"))
    assert start("--config", str(bigger)) == 0  # more participants: the next runs
    assert len(store.sessions("pilot")) == 9 and [(s.token, s.agent) for s in store.sessions("pilot")][:6] == first


def test_a_changed_study_file_is_refused_naming_what_changed(tmp_path, start):
    path = _write(tmp_path)
    assert start("--config", str(path)) == 0
    _write(tmp_path, STUDY.replace("queries = 2", "queries = 5"))
    with pytest.raises(ConfigurationError, match=r"n_queries 2 -> 5"):
        start("--config", str(path))
    _write(tmp_path, STUDY.replace('assignment = "balanced"', 'assignment = "rotate"'))
    with pytest.raises(ConfigurationError, match=r"assignment \"balanced\" -> \"rotate\""):
        start("--config", str(path))
    _write(tmp_path, STUDY.replace("CODE-7", "CODE-8"))
    with pytest.raises(ConfigurationError, match=r"texts.completion_code \"CODE-7\" -> \"CODE-8\""):
        start("--config", str(path))
    _write(tmp_path)
    assert start("--config", str(path)) == 0  # restored: served again


@pytest.mark.parametrize(
    "text, message",
    [
        ('domain = "pizza"\nagent = "inquire"\nqueires = 3\n', "unknown key 'queires'; known keys: name, domain"),
        ('domain = "pizza"\nagent = "inquire"\n[texts]\nconsnet = "x"\n', "unknown key 'consnet'; known keys: consent"),
        ('domain = "pizza"\n', "give agent"),
        ('agent = "inquire"\n', "domain is missing"),
        ('domain = "pizza"\nagent = "inquire"\nqueries = "3"\n', "queries must be int"),
        ('domain = "pizza"\nagent = "inquire"\nqueries = true\n', "queries must be int"),
        ('domain = "pizza"\nagents = ["inquire", "inquire"]\n', "distinct"),
        ('domain = "pizza"\nagent = "inquire"\nassignment = "random"\n', "assignment must be one of rotate, balanced"),
        ('domain = "pizza"\nagent = "inquire"\nsessions = -1\n', "sessions must be >= 0"),
        ('domain = "pizza"\nagent = "inquire"\n[texts]\nthanks_file = "missing.txt"\n', "cannot read thanks_file"),
        ('domain = "pizza"\nagent = "inquire"\n[texts]\npractice = "no-such-kind"\n', "no-such-kind"),
        ('domain = "pizza"\nagent = "inquire\n', "not valid TOML"),
    ],
)
def test_a_bad_study_file_is_refused_in_one_line(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigurationError, match=re.escape(message)) as info:
        read_study_file(path)
    assert "\n" not in str(info.value)


def test_study_options_beside_a_study_file_are_refused(tmp_path, start):
    path = _write(tmp_path)
    for extra, named in (
        (["--queries", "3"], "--queries"),
        (["--study", "x"], "--study"),
        (["--sessions", "2"], "--sessions"),
        (["--completion-code", "Z"], "--completion-code"),
    ):
        with pytest.raises(ConfigurationError, match=f"drop {named}"):
            start("--config", str(path), *extra)


def test_the_balanced_assignment_is_seeded_and_balanced_in_every_block():
    agents = ("a", "b", "c")
    order = [assign_agent(agents, r, 5, "balanced") for r in range(30)]
    assert order == [assign_agent(agents, r, 5, "balanced") for r in range(30)]  # seeded: the same again
    assert order != [assign_agent(agents, r, 6, "balanced") for r in range(30)]
    for block in range(10):
        assert sorted(order[3 * block : 3 * block + 3]) == ["a", "b", "c"]
    assert len({tuple(order[i : i + 3]) for i in range(0, 30, 3)}) > 1  # not simply in turn
    assert [assign_agent(agents, r, 5, "rotate") for r in range(4)] == ["a", "b", "c", "a"]


def test_several_studies_in_one_database_have_their_own_links_and_exports(tmp_path, start, capsys):
    from inquire_opt.teach.export import export_study

    a = _write(tmp_path, STUDY, "a.toml")
    b = _write(
        tmp_path, STUDY.replace('name = "pilot"', 'name = "main"').replace("sessions = 6", "sessions = 2"), "b.toml"
    )
    assert start("--config", str(a)) == 0 and start("--config", str(b)) == 0
    capsys.readouterr()
    assert start() == 0  # no study named: serve the database's studies as they are
    out = capsys.readouterr().out
    store = Store(tmp_path / "s.sqlite")
    assert store.study_names() == ["pilot", "main"]
    assert out.count("researcher view:") == 2 and out.count("participant ") == 8
    assert store.researcher_token("pilot") != store.researcher_token("main")
    assert len(store.sessions("pilot")) == 6 and len(store.sessions("main")) == 2
    with pytest.raises(ConfigurationError, match="several studies"):
        start("--sessions", "3")
    with pytest.raises(ConfigurationError, match="no finished session"):
        export_study(store, "main", tmp_path / "out")


def test_sets_ahead_and_the_background_reach_the_app(start, monkeypatch):
    import inquire_opt.teach.app as app_module

    made = []
    monkeypatch.setattr(app_module, "create_app", lambda store, **options: made.append(options) or object())
    assert start() == 0 and start("--ahead", "20", "--background", "threads") == 0
    assert [(m["ahead"], m["background"]) for m in made] == [(3, "processes"), (20, "threads")]
    for bad in ("0", "101"):
        with pytest.raises(
            ConfigurationError, match=f"--ahead must be a number of sample sets from 1 to 100, got {bad}"
        ):
            start("--ahead", bad)


def test_the_serving_options_are_checked(tmp_path, start, capsys):
    for port in ("-1", "0", "99999"):
        with pytest.raises(ConfigurationError, match=f"--port must be a TCP port from 1 to 65535, got {port}"):
            start("--port", port)
    (tmp_path / "folder").mkdir()
    with pytest.raises(ConfigurationError, match="is a directory"):
        start("--db", str(tmp_path / "folder"))
    (tmp_path / "notes.txt").write_text("not a database " * 100)
    with pytest.raises(ConfigurationError, match="is not an SQLite study database"):
        start("--db", str(tmp_path / "notes.txt"))
    import sqlite3

    other = sqlite3.connect(tmp_path / "other.sqlite")
    other.execute("CREATE TABLE invoices (id INTEGER)")
    other.commit()
    other.close()
    with pytest.raises(ConfigurationError, match="SQLite database of something else"):
        start("--db", str(tmp_path / "other.sqlite"))
    capsys.readouterr()
    assert start("--host", "0.0.0.0", "--domain", "pizza", "-N", "12", "-M", "8", "--queries", "2") == 0
    err = capsys.readouterr().err
    assert "warning: bound to 0.0.0.0" in err and "reverse proxy" in err
    assert start.served[-1]["host"] == "0.0.0.0"
    assert start("--host", "127.0.0.1") == 0
    assert "warning" not in capsys.readouterr().err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_second_server_on_one_database_is_refused_naming_the_first(tmp_path):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    db, port = tmp_path / "s.sqlite", _free_port()
    log = tmp_path / "first.log"
    args = [
        sys.executable,
        "-m",
        "inquire_opt.cli",
        "teach",
        "--db",
        str(db),
        "--domain",
        "pizza",
        "-N",
        "12",
        "-M",
        "8",
        "--queries",
        "2",
    ]
    with open(log, "w") as out:
        first = subprocess.Popen([*args, "--port", str(port)], stdout=out, stderr=subprocess.STDOUT, env=env)
    try:
        for _ in range(600):
            if "participant 0" in log.read_text():
                break
            assert first.poll() is None, log.read_text()
            time.sleep(0.05)
        second = subprocess.run(
            [*args, "--port", str(_free_port()), "--sessions", "2"],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
            check=False,
        )
        assert second.returncode != 0
        assert (
            f"served by another inquire-opt teach (PID {first.pid}, serving http://127.0.0.1:{port}" in second.stderr
        ), second.stderr
        assert len(second.stderr.strip().splitlines()) == 1
        assert len(Store(db).sessions("pizza")) == 1  # the refused one wrote nothing
    finally:
        first.terminate()
        first.wait(10)
    from inquire_opt.teach.serverlock import ServerLock

    with ServerLock(db, "x"):  # the OS released the lock with the first server
        other = tmp_path / "elsewhere"
        other.mkdir()
        (other / "link.sqlite").symlink_to(db)
        with pytest.raises(ConfigurationError, match="served by another"):  # the same file by another name
            ServerLock(other / "link.sqlite").acquire()


def test_study_config_in_memory_matches_the_file(tmp_path):
    spec = read_study_file(_write(tmp_path))
    same = study_config(
        "pizza",
        agents=("binary-only", "preferences-only", "inquire"),
        n_trajectories=12,
        n_weights=8,
        n_queries=2,
        n_test_states=1,
        seed=3,
        costs={**study_config("pizza", n_trajectories=12, n_weights=8).costs, "preference": 10, "binary": 5},
    )
    assert spec.config.to_json() == same.to_json() and spec.sessions == 6 and spec.assignment == "balanced"


def test_a_refused_start_leaves_no_new_database_behind(tmp_path, start):
    bad = tmp_path / "bad.toml"
    bad.write_text('domain = "pizza"\nagent = "inquire"\nqueires = 3\n', encoding="utf-8")
    with pytest.raises(ConfigurationError, match="queires"):
        start("--config", str(bad))
    with pytest.raises(ConfigurationError):
        start("--domain", "no-such-domain")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]
    assert start("--domain", "pizza", "-N", "12", "-M", "8", "--queries", "2") == 0
    with pytest.raises(ConfigurationError):  # an existing database is kept, whatever fails
        start("--study", "other", "--domain", "no-such-domain")
    assert Store(tmp_path / "s.sqlite").study_names() == ["pizza"]


def test_a_changed_command_line_study_is_refused_naming_what_changed(tmp_path, start):
    base = ["--study", "s", "--domain", "pizza", "-N", "12", "-M", "8", "--queries", "2"]
    assert start(*base) == 0
    with pytest.raises(ConfigurationError, match=r"study 's' exists .* \(n_queries 2 -> 3; n_weights 8 -> 9\)"):
        start(*base, "--queries", "3", "-M", "9")
    assert start(*base) == 0 and len(Store(tmp_path / "s.sqlite").sessions("s")) == 1
