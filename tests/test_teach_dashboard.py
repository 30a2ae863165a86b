"""The researcher's dashboard: watching, creating, withdrawing, deleting and exporting sessions.

The HTTP tests use Starlette's client; the last test drives the page in headless Chromium
(the table reloads itself while a participant answers; the buttons and the download work).
"""

from __future__ import annotations

import csv
import io
import os
import re
import socket
import subprocess
import sys
import time
import urllib.request
import zipfile
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

from inquire_opt.teach.study import Store, study_config

SMALL = {"n_trajectories": 12, "n_weights": 8, "n_queries": 2, "n_test_states": 1}
pytestmark = pytest.mark.filterwarnings("ignore:Using `httpx`")


def TestClient(app):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from starlette.testclient import TestClient as Client
    return Client(app)


def _app(store, **kw):
    from inquire_opt.teach.app import create_app

    return create_app(store, wait_seconds=30.0, **kw)


@pytest.fixture
def study(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    rtoken = store.create_study("pilot", study_config("pizza", agents=("binary-only", "preferences-only"), **SMALL))
    store.set_texts("pilot", {"consent": ""})
    store.create_session("pilot", "first")
    return store, rtoken


def _answer_all(client, token: str, k_total: int = 2) -> None:
    for k in range(1, k_total + 1):
        client.get(f"/s/{token}")
        assert client.post(f"/s/{token}/answer", json={"query": k, "choice": 0}).status_code == 200
    client.get(f"/s/{token}")


def test_the_dashboard_shows_progress_times_and_the_live_estimate(study):
    store, rtoken = study
    token = store.sessions("pilot")[0].token
    with TestClient(_app(store)) as client:
        before = client.get(f"/r/{rtoken}/sessions.json").json()["sessions"][0]
        assert before["answered"] == 0 and before["state"] == "not opened yet" and before["w_mean"] is None
        client.get(f"/s/{token}")
        assert client.post(f"/s/{token}/answer", json={"query": 1, "choice": 1}).status_code == 200
        client.get(f"/s/{token}")  # query 2 is ready: the belief after answer 1
        now = client.get(f"/r/{rtoken}/sessions.json").json()["sessions"][0]
        assert now["answered"] == 1 and now["total"] == 2
        assert now["answers"][0]["k"] == 1 and now["answers"][0]["seconds"] >= 0
        assert now["median_answer_seconds"] is not None
        assert len(now["w_mean"]) == 4 and 0 <= now["distance"] <= 1  # pizza: d = 4
        assert now["practice"] is None  # this study has no practice question
        page = client.get(f"/r/{rtoken}")
        assert page.headers["cache-control"] == "no-store" and page.headers["referrer-policy"] == "no-referrer"
        assert "setTimeout(refresh" in page.text and 'data-answered="1"' in page.text
        assert 'data-answered="1"' in client.get(f"/r/{rtoken}/table").text
        client.post(f"/s/{token}/answer", json={"query": 2, "choice": 0})
        client.get(f"/s/{token}")
        done = client.get(f"/r/{rtoken}/sessions.json").json()["sessions"][0]
        assert done["state"] == "finished" and len(done["w_mean"]) == 4


def test_the_practice_answer_is_shown_apart(study):
    store, rtoken = study
    store.set_texts("pilot", {"consent": "", "practice": "auto"})
    token = store.sessions("pilot")[0].token
    with TestClient(_app(store)) as client:
        client.get(f"/s/{token}")
        assert client.post(f"/s/{token}/answer", json={"query": 0, "choice": 1}).json().get("practice")
        shown = client.get(f"/r/{rtoken}/sessions.json").json()["sessions"][0]
        assert shown["answered"] == 0 and shown["practice"]["answer"] == '{"choice": 1}'
        assert "practice. " in client.get(f"/r/{rtoken}/table").text


def test_new_withdrawn_and_deleted_sessions(study):
    store, rtoken = study
    with TestClient(_app(store)) as client:
        made = client.post(f"/r/{rtoken}/sessions", data={"label": "batch", "count": "3"}, follow_redirects=False)
        assert made.status_code == 303
        assert [s.label for s in store.sessions("pilot")] == ["first", "batch", "batch", "batch"]
        for bad in ("0", "51", "x"):
            assert client.post(f"/r/{rtoken}/sessions", data={"count": bad}).status_code == 400
        first, second = store.sessions("pilot")[:2]
        client.get(f"/s/{first.token}")
        assert client.post(f"/s/{first.token}/answer", json={"query": 1, "choice": 0}).status_code == 200
        client.get(f"/s/{first.token}")
        runner = client.app.state.teach._runners[first.token]
        assert runner._thread.is_alive()  # waiting for answer 2
        assert client.post(f"/r/{rtoken}/sessions/0/withdraw", follow_redirects=False).status_code == 303
        runner._thread.join(10)
        assert not runner._thread.is_alive() and runner.phase == "stopped"  # the session's thread ended
        assert first.token not in client.app.state.teach._runners
        assert client.get(f"/s/{first.token}").status_code == 410
        assert client.post(f"/s/{first.token}/answer", json={"query": 2, "choice": 0}).status_code == 410
        assert store.count_answers(first.token) == 1  # kept
        listed = client.get(f"/r/{rtoken}/sessions.json").json()["sessions"]
        assert listed[0]["state"] == "withdrawn"
        assert client.post(f"/r/{rtoken}/sessions/1/delete").status_code == 400  # no confirmation
        client.get(f"/s/{second.token}")
        client.post(f"/s/{second.token}/answer", json={"query": 1, "choice": 0})
        assert (
            client.post(
                f"/r/{rtoken}/sessions/1/delete", data={"confirm": "delete"}, follow_redirects=False
            ).status_code
            == 303
        )
        assert store.session(second.token) is None and store.answers(second.token) == []
        assert client.get(f"/s/{second.token}").status_code == 404
        assert client.post(f"/r/{rtoken}/sessions/99/delete", data={"confirm": "delete"}).status_code == 404
        assert [s.run for s in store.sessions("pilot")] == [0, 2, 3]
        # a new session never reuses a deleted run's index... it takes the next one
        client.post(f"/r/{rtoken}/sessions", data={"count": "1"})
        assert [s.run for s in store.sessions("pilot")] == [0, 2, 3, 4]


def test_the_export_downloads_records_answers_and_a_report(study):
    store, rtoken = study
    store.create_session("pilot", '=HYPERLINK("x")')
    store.create_session("pilot", "to withdraw")
    with TestClient(_app(store)) as client:
        early = zipfile.ZipFile(io.BytesIO(client.get(f"/r/{rtoken}/export.zip").content))
        assert sorted(early.namelist()) == ["pilot/answers.csv", "pilot/report.md", "pilot/sessions.csv"]
        sessions = store.sessions("pilot")
        _answer_all(client, sessions[0].token)
        _answer_all(client, sessions[1].token)
        client.get(f"/s/{sessions[2].token}")
        client.post(f"/s/{sessions[2].token}/answer", json={"query": 1, "choice": 1})
        client.post(f"/r/{rtoken}/sessions/2/withdraw")
        reply = client.get(f"/r/{rtoken}/export.zip")
        assert reply.headers["content-type"] == "application/zip"
        assert 'filename="pilot-export.zip"' in reply.headers["content-disposition"]
        names = zipfile.ZipFile(io.BytesIO(reply.content)).namelist()
        for name in ("records.csv", "answers.csv", "sessions.csv", "report.md", "auc.md", "config.json"):
            assert f"pilot/{name}" in names, names
        z = zipfile.ZipFile(io.BytesIO(reply.content))
        records = list(csv.DictReader(io.StringIO(z.read("pilot/records.csv").decode())))
        assert {r["run"] for r in records} == {"0", "1"}  # the withdrawn session is left out
        answers = list(csv.DictReader(io.StringIO(z.read("pilot/answers.csv").decode())))
        assert len(answers) == 4 and {a["run"] for a in answers} == {"0", "1"}
        rows = list(csv.DictReader(io.StringIO(z.read("pilot/sessions.csv").decode())))
        assert [r["state"] for r in rows] == ["finished", "finished", "withdrawn"]
        assert rows[1]["label"].startswith("'=")  # a formula stays text
        report = z.read("pilot/report.md").decode()
        assert "# Study pilot" in report and "AUC" in report and "| 2 |" in report
        direct = client.get(f"/r/{rtoken}/answers.csv").text
        assert direct.splitlines()[0].startswith("run,label,agent,k,interaction,answer,seconds")
        assert len(direct.splitlines()) == 5


def test_researcher_routes_need_the_studys_token(study, tmp_path):
    store, rtoken = study
    other = store.create_study("other", study_config("pizza", agents=("binary-only",), **SMALL))
    store.create_session("other", "theirs")
    with TestClient(_app(store)) as client:
        for route in ("", "/table", "/sessions.json", "/export.zip", "/answers.csv"):
            assert client.get(f"/r/not-a-token{route}").status_code == 404
        assert client.post("/r/not-a-token/sessions", data={"count": "1"}).status_code == 404
        assert client.post("/r/not-a-token/sessions/0/delete", data={"confirm": "delete"}).status_code == 404
        mine = client.get(f"/r/{rtoken}/sessions.json").json()
        theirs = client.get(f"/r/{other}/sessions.json").json()
        assert [s["label"] for s in mine["sessions"]] == ["first"]
        assert [s["label"] for s in theirs["sessions"]] == ["theirs"]
        client.post(f"/r/{other}/sessions/0/delete", data={"confirm": "delete"})
        assert len(store.sessions("pilot")) == 1  # another study's run 0 untouched


# ----------------------------------------------------------------------------- Chromium

CHROMIUM = os.environ.get("INQUIRE_CHROMIUM", "/usr/bin/chromium")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="needs Chromium")
def test_the_dashboard_in_chromium_refreshes_creates_withdraws_and_downloads(tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    db, port = tmp_path / "s.sqlite", _free_port()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    log = tmp_path / "server.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "inquire_opt.cli",
                "teach",
                "--db",
                str(db),
                "--study",
                "w",
                "--domain",
                "pizza",
                "-N",
                "12",
                "-M",
                "8",
                "--queries",
                "2",
                "--tests",
                "1",
                "--agent",
                "binary-only",
                "--consent",
                "none",
                "--port",
                str(port),
            ],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
        )
    try:
        for _ in range(600):
            text = log.read_text()
            if "participant 0" in text:
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/favicon.ico", timeout=1).close()
                    break
                except OSError:
                    pass
            assert proc.poll() is None, text
            time.sleep(0.05)
        researcher = re.findall(r"researcher view: (\S+)", log.read_text())[0]
        link = re.findall(r"participant 0 .*: (http\S+)", log.read_text())[0]
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
            try:
                page = browser.new_page(accept_downloads=True)
                page.goto(researcher)
                page.wait_for_selector('tr.session[data-answered="0"]')
                person = browser.new_page()
                person.goto(link)
                for _ in range(3):  # a practice question (query 0) may come first
                    person.wait_for_selector("#query:not(.loading) button.choice")
                    k = int(person.get_attribute("#query", "data-k"))
                    with person.expect_navigation():
                        person.click("button.choice >> nth=0")
                    if k >= 1:
                        break
                # the dashboard shows the answer without being reloaded by anyone
                page.wait_for_selector('tr.session[data-answered="1"]', timeout=20_000)
                assert int(page.evaluate("document.body.dataset.refreshes || 0")) >= 1
                page.fill("input[name=label]", "walk-in")
                with page.expect_navigation():
                    page.click("#new-session")
                assert page.locator("tr.session").count() == 2 and "walk-in" in page.inner_text("#sessions")
                page.on("dialog", lambda dialog: dialog.accept())
                with page.expect_navigation():
                    page.click('tr.session[data-run="1"] button.withdraw')
                assert page.get_attribute('tr.session[data-run="1"]', "data-state") == "withdrawn"
                with page.expect_download() as download:
                    page.click("#export")
                saved = Path(download.value.path())
                names = zipfile.ZipFile(saved).namelist()
                assert "w/answers.csv" in names and "w/report.md" in names
                with page.expect_navigation():
                    page.click('tr.session[data-run="1"] button.delete')
                assert page.locator("tr.session").count() == 1
            finally:
                browser.close()
    finally:
        proc.terminate()
        proc.wait(10)
