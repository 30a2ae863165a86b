"""The study app without a browser: the store, answer checks, replay, export, the terminal teacher."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

from inquire_opt.core.teacher import Teacher  # noqa: E402
from inquire_opt.core.types import SKIP  # noqa: E402
from inquire_opt.errors import ConfigurationError  # noqa: E402
from inquire_opt.running.experiment import Unit, run_unit  # noqa: E402
from inquire_opt.teach.answers import AnswerError, learner_answer, parse_body  # noqa: E402
from inquire_opt.teach.session import SessionRunner, StudyShared  # noqa: E402
from inquire_opt.teach.study import Store, study_config  # noqa: E402
from inquire_opt.teach.terminal import TerminalTeacher  # noqa: E402
from inquire_opt.teach.views import make_view  # noqa: E402

SMALL = dict(n_trajectories=12, n_weights=8, n_queries=3, n_test_states=1)


def script(query, i):
    """The scripted person: a fixed answer of the query's type."""
    kind = query.interaction
    if kind == "preference":
        return {"choice": i % 2}
    if kind == "binary":
        return {"good": i % 2 == 0}
    return {"controls": np.clip(np.asarray(query.trajectories[0].controls) * 0.5, -1, 1).tolist()}


class Scripted(Teacher):
    def __init__(self, domain, w_star=None, *, view=None):
        super().__init__(domain, None)
        self.view, self.i = view, 0

    def answer(self, query, rng):
        self.i += 1
        return learner_answer(script(query, self.i), query, self.view)


def _drive(runner: SessionRunner, view, stop_after: int | None = None) -> list[str]:
    shown = []
    while True:
        assert runner.wait_ready(60)
        if runner.done or runner.error:
            assert runner.error is None, runner.error
            return shown
        p = runner.pending
        shown.append(p.query.interaction + str(np.asarray(p.query.trajectories.phi).round(8).tolist()))
        if stop_after is not None and len(shown) > stop_after:
            return shown
        saved = script(p.query, p.k)
        runner.submit(p.k, saved, lambda pending: learner_answer(saved, pending.query, view))
        with pytest.raises(AnswerError) as twice:  # a double click: the second answer finds no query
            runner.submit(p.k, saved, lambda pending: learner_answer(saved, pending.query, view))
        assert twice.value.status == 409


@pytest.mark.parametrize("domain", ["pizza", "lds"])
def test_a_session_gives_the_records_of_run_unit_and_resumes_by_replay(tmp_path, domain):
    config = study_config(domain, agents=("inquire",), **SMALL)
    store = Store(tmp_path / "s.sqlite")
    store.create_study("s", config)
    session = store.create_session("s")
    shared = StudyShared("s", config)
    view = make_view(config.make_domain())

    def decode(saved, query, dom):
        return learner_answer(saved, query, make_view(dom))

    first = SessionRunner(shared, session, store, decode).start()
    shown = _drive(first, view, stop_after=1)  # answers query 1, sees query 2, then "the server dies"
    assert store.count_answers(session.token) == 1
    second = SessionRunner(StudyShared("s", config), store.session(session.token), store, decode).start()
    resumed = _drive(second, view)
    assert resumed[0] == shown[1]  # the same next query after the restart
    records, _ = store.results(session.token)
    expected, _ = run_unit(
        config.__class__(**{**config.__dict__, "teacher": Scripted, "teacher_options": {"view": view}}),
        Unit("inquire", 0, 0),
    )
    assert json.loads(json.dumps(expected)) == records


def test_answers_are_checked_against_the_query():
    config = study_config("lds", agents=("inquire",), **SMALL)
    domain = config.make_domain()
    view = make_view(domain)
    from inquire_opt.core.interactions import get_interaction

    samples = domain.sample_trajectories(domain.random_state(np.random.default_rng(0)), 12, np.random.default_rng(1))
    pref, corr = (
        get_interaction("preference").make_query(3, samples),
        get_interaction("correction").make_query(2, samples),
    )
    assert learner_answer({"choice": 1}, pref, view) == 1
    traj = learner_answer({"controls": np.zeros((15, 4)).tolist()}, corr, view)
    assert traj.phi.shape == (8,)
    for saved, query, status in [
        ({"choice": 2}, pref, 422),
        ({"choice": True}, pref, 422),
        ({"good": 1}, pref, 422),
        ({"controls": [[1.5] * 4] * 15}, corr, 422),
        ({"controls": [[0] * 3] * 15}, corr, 422),
        ({"controls": [["a"] * 4] * 15}, corr, 422),
        ({"alternative": 9}, corr, 422),
    ]:
        with pytest.raises(AnswerError) as err:
            learner_answer(saved, query, view, alternatives=[])
        assert err.value.status == status
    pizza = study_config("pizza", agents=("inquire",), **SMALL).make_domain()
    pizza_view, state = make_view(pizza), pizza.random_state(np.random.default_rng(0))
    assert pizza_view.make(state, [1.0, -2.0]).controls.tolist() == [1.0, -2.0]
    for point in ([20.0, 0.0], [1.0], [np.nan, 0.0], "here"):
        with pytest.raises(AnswerError) as err:
            pizza_view.make(state, point)
        assert err.value.status == 422
    for body in ([], {"choice": 0}, {"query": "1", "choice": 0}, {"query": 1, "choice": 0, "good": True}):
        with pytest.raises(AnswerError):
            parse_body(body)
    assert parse_body({"query": 2, "good": False}) == (2, {"good": False})


def test_store_keeps_studies_sessions_and_answers(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    config = study_config("pizza", agents=("inquire", "preferences-only"), **SMALL)
    token = store.create_study("pilot", config)
    assert store.create_study("pilot", config) == token  # the same configuration: the same study
    with pytest.raises(ConfigurationError, match="another configuration"):
        store.create_study("pilot", study_config("pizza", agents=("inquire",), **SMALL))
    with pytest.raises(ConfigurationError):
        store.create_study("no spaces", config)
    a, b, c = (store.create_session("pilot") for _ in range(3))
    assert (a.run, b.run, c.run) == (0, 1, 2) and (a.agent, b.agent, c.agent) == (
        "inquire",
        "preferences-only",
        "inquire",
    )
    assert len({a.token, b.token, c.token, token}) == 4 and min(len(t) for t in (a.token, token)) >= 32
    store.save_answer(a.token, 1, "preference", {"choice": 0})
    with pytest.raises(ConfigurationError):
        store.save_answer(a.token, 3, "preference", {"choice": 0})  # not the next one
    assert store.study_of_researcher(a.token) is None and store.session(token) is None
    assert store._rows("PRAGMA journal_mode")[0][0] == "wal"
    assert [x["answer"] for x in Store(tmp_path / "s.sqlite").answers(a.token)] == [{"choice": 0}]


def test_terminal_teacher_and_export_then_report(tmp_path):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    out = tmp_path / "term"
    cmd = [
        sys.executable,
        "-m",
        "inquire_opt.cli",
        "teach",
        "--terminal",
        "--domain",
        "pizza",
        "-N",
        "12",
        "-M",
        "8",
        "--queries",
        "3",
        "--tests",
        "1",
        "--out",
        str(out),
    ]
    done = subprocess.run(cmd, input="x\n1\ny\n2\nn\n1\n", capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "(or s to skip)" in done.stdout and "cm from the nearest one" in done.stdout
    rows = (out / "records.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 and {r.split(",")[4] for r in rows[2:]} <= {"preference", "binary"}
    assert json.loads((out / "config.json").read_text())["status"] == "finished"
    # a finished study exports like a run, and report reads it
    db = tmp_path / "s.sqlite"
    store = Store(db)
    config = study_config("pizza", agents=("inquire",), **SMALL)
    store.create_study("pilot", config)
    s = store.create_session("pilot", "p1")
    store.create_session("pilot", "p2")  # unfinished: left out of the records
    runner = SessionRunner(
        StudyShared("pilot", config), s, store, lambda saved, q, dom: learner_answer(saved, q, make_view(dom))
    ).start()
    _drive(runner, make_view(config.make_domain()))
    folder = tmp_path / "export"
    done = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "teach", "export", "pilot", "--db", str(db), "--out", str(folder)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "1 unfinished" in done.stdout
    import csv

    with open(folder / "records.csv", newline="") as fh:
        records = list(csv.DictReader(fh))
    assert len(records) == 4 and all(float(r["answer_seconds"]) >= 0 for r in records[1:])
    assert records[1]["session_label"] == "p1" and (folder / "auc.md").is_file() and (folder / "answers.csv").is_file()
    assert json.loads((folder / "config.json").read_text())["teacher"] == "person"
    report = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "report", str(folder)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert report.returncode == 0, report.stderr


def test_terminal_teacher_reads_until_a_valid_answer():
    config = study_config("lds", agents=("inquire",), **SMALL)
    domain = config.make_domain()
    samples = domain.sample_trajectories(domain.random_state(np.random.default_rng(0)), 12, np.random.default_rng(1))
    from inquire_opt.core.interactions import get_interaction

    out = io.StringIO()
    teacher = TerminalTeacher(domain, stdin=io.StringIO("3\n2\n"), stdout=out)
    assert teacher.answer(get_interaction("preference").make_query(0, samples), np.random.default_rng(0)) == 1
    assert "from the goal" in out.getvalue() and teacher.can_answer("binary") and not teacher.can_answer("correction")
    with pytest.raises(KeyboardInterrupt):
        teacher.answer(get_interaction("binary").make_query(0, samples), np.random.default_rng(0))
    # any finite choice set is answered by its own words, and "s" skips
    teacher = TerminalTeacher(domain, stdin=io.StringIO("4\n3\ns\n"), stdout=out)
    weak = get_interaction("weak-preference")
    assert teacher.answer(weak.make_query(0, samples), np.random.default_rng(0)) == 2  # "about equal"
    assert teacher.answer(weak.make_query(1, samples), np.random.default_rng(0)) is SKIP
    assert "3 = About equal" in out.getvalue()


@pytest.mark.filterwarnings("ignore:Using `httpx`")  # starlette 1.x test client: httpx is deprecated there
def test_a_domain_without_an_editor_is_taught_by_picking_alternatives(tmp_path):

    from starlette.testclient import TestClient

    from inquire_opt.teach.app import create_app

    store = Store(tmp_path / "s.sqlite")
    config = study_config("parameter-estimation", agents=("corrections-only",), **{**SMALL, "n_queries": 2})
    store.create_study("pe", config)
    token = store.create_session("pe").token
    with TestClient(create_app(store)) as client:
        for k in (1, 2):
            page = client.get(f"/s/{token}").text
            assert f'data-k="{k}" data-interaction="correction"' in page and page.count("pick this one") == 8
            assert page.count('class="bars"') >= 9  # the eight scores as bars: the shown one and 8 to pick
            bad = client.post(f"/s/{token}/answer", json={"query": k, "alternative": 8})
            assert bad.status_code == 422 and "does not exist" in bad.json()["error"]
            assert client.post(f"/s/{token}/answer", json={"query": k, "alternative": k}).status_code == 200
        assert 'id="finished"' in client.get(f"/s/{token}").text
        assert client.get("/s/" + token[:-1] + "x").status_code == 404
    records, _ = store.results(token)
    assert [r["interaction"] for r in records] == ["", "correction", "correction"]


@pytest.mark.filterwarnings("ignore:Using `httpx`")  # starlette 1.x test client: httpx is deprecated there
def test_a_practice_question_is_answered_first_saved_apart_and_changes_no_record(tmp_path):
    """Query 0 is the practice question (the kind the agent asks; a comparison when it asks them):
    it is shown first, refused answers change nothing, real answers wait for it, its answer is
    saved apart and exported to practice.csv, and the records equal those of a study without it."""
    from starlette.testclient import TestClient

    from inquire_opt.teach.app import create_app
    from inquire_opt.teach.export import export_study
    from inquire_opt.teach.practice import practice_kind

    store = Store(tmp_path / "s.sqlite")
    config = study_config("lds", agents=("inquire",), **{**SMALL, "n_queries": 2})
    for study, practice in (("with", "auto"), ("without", "none")):
        store.create_study(study, config)
        store.set_texts(study, {"practice": practice})
    tokens = {study: store.create_session(study).token for study in ("with", "without")}
    domain = config.make_domain()
    assert practice_kind("auto", config, domain, "inquire").name == "preference"
    assert practice_kind("auto", config, domain, "demo-only").name == "demonstration"
    assert practice_kind("none", config, domain, "inquire") is None
    assert practice_kind("ranking", config, domain, "inquire").name == "ranking"
    pe = study_config("parameter-estimation", **SMALL)
    with pytest.raises(ConfigurationError, match="does not ask it"):
        practice_kind("demonstration", pe, pe.make_domain(), "inquire")
    with TestClient(create_app(store)) as client:
        token = tokens["with"]
        page = client.get(f"/s/{token}").text
        assert 'data-k="0" data-interaction="preference"' in page and 'id="practice-note"' in page
        assert client.get(f"/s/{token}").text == page  # the same practice question again
        real = client.post(f"/s/{token}/answer", json={"query": 1, "choice": 0})
        assert real.status_code == 409 and "practice question first" in real.json()["error"]
        assert client.post(f"/s/{token}/answer", json={"query": 0, "choice": 7}).status_code == 422
        assert store.practice_answer(token) is None
        assert client.post(f"/s/{token}/answer", json={"query": 0, "choice": 1}).json()["practice"] is True
        again = client.post(f"/s/{token}/answer", json={"query": 0, "choice": 0})
        assert again.status_code == 409 and store.practice_answer(token)["answer"] == {"choice": 1}
        for _study, token in tokens.items():
            for k in (1, 2):
                page = client.get(f"/s/{token}").text
                assert f'data-k="{k}"' in page and 'id="practice-note"' not in page
                kind = page.split('data-interaction="')[1].split('"')[0]
                body = {"choice": 0} if kind in ("preference", "binary") else {"skip": True}
                assert client.post(f"/s/{token}/answer", json={"query": k, **body}).status_code == 200
            assert 'id="finished"' in client.get(f"/s/{token}").text
    assert store.count_answers(tokens["with"]) == 2 and store.practice_answer(tokens["without"]) is None
    assert store.results(tokens["with"])[0] == store.results(tokens["without"])[0]  # the learner never saw it
    export_study(store, "with", tmp_path / "out")
    practice = (tmp_path / "out" / "practice.csv").read_text().splitlines()
    assert len(practice) == 2 and practice[0].startswith("run,label,agent,interaction,answer")
    assert "preference" in practice[1] and '{""choice"": 1}' in practice[1]


def test_the_curve_editors_controls_interpolate_the_handles_over_the_parts():
    """curve_controls (what the curve editor's page script sends): from rest, the straight line
    through the handles; handles left where the start is give the start back; clipped to the range."""
    from inquire_opt.teach.views import curve_controls

    knots = np.array([[1.0], [0.0], [-0.5]])  # 3 handles on 5 parts: at parts 0, 2 and 4
    np.testing.assert_allclose(curve_controls(np.zeros((5, 1)), knots).ravel(), [1.0, 0.5, 0.0, -0.25, -0.5])
    rng = np.random.default_rng(0)
    start = rng.uniform(-1, 1, (15, 4))
    pos = np.arange(6) * 14 / 5
    left = np.stack([[np.interp(p, np.arange(15), start[:, c]) for c in range(4)] for p in pos])
    np.testing.assert_allclose(curve_controls(start, left), start.round(3), atol=1e-12)
    pulled = curve_controls(start, left + np.eye(6, 4) * 5)  # handle c of control c far up: held at 1
    assert pulled[0, 0] == pulled[3, 1] == 1.0 and pulled.min() >= -1.0
    # a handle moves the parts between its neighbours only (handle 0 at part 0: parts 0-2; handle 1 at 2.8: 0-5)
    assert np.array_equal(pulled[3:, 0], start[3:, 0].round(3)) and np.array_equal(pulled[6:, 1], start[6:, 1].round(3))
    assert np.all(pulled[:3, 0] > start[:3, 0] - 1e-9)
