"""Serving a study for real: the defects a coordinator found, each refused or fixed.

The researcher's form without python-multipart, links on a chosen public base URL (never
from the Host header), bounded bodies and JSON depth, a finished session's status, the
favicon, a blind participant page, idempotent start commands, the terminal's answer
columns, and the correction page of a domain without an editor showing what to improve.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")


def TestClient(app):  # noqa: N802 - starlette's client, imported where its httpx warning is filtered
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from starlette.testclient import TestClient as Client
    return Client(app)


from inquire_opt.teach.app import create_app, json_depth  # noqa: E402
from inquire_opt.teach.study import Store, study_config  # noqa: E402

SMALL = dict(n_trajectories=12, n_weights=8, n_queries=2, n_test_states=1)
pytestmark = pytest.mark.filterwarnings("ignore:Using `httpx`")  # starlette's test client on httpx


@pytest.fixture
def study(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    rtoken = store.create_study("pilot", study_config("pizza", agents=("binary-only",), **SMALL))
    token = store.create_session("pilot").token
    return store, rtoken, token


def test_the_researchers_form_creates_a_session_and_links_use_the_base_url(study):
    store, rtoken, _ = study
    app = create_app(store, base_url="https://study.example.org/inquire")
    with TestClient(app) as client:
        done = client.post(
            f"/r/{rtoken}/sessions",
            data={"label": "p2 =HYPERLINK(x)"},
            follow_redirects=False,
            headers={"Host": "evil.example.com"},
        )
        assert done.status_code == 303 and done.headers["location"] == f"https://study.example.org/inquire/r/{rtoken}"
        sessions = client.get(f"/r/{rtoken}/sessions.json", headers={"Host": "evil.example.com"}).json()["sessions"]
        assert [s["label"] for s in sessions] == ["", "p2 =HYPERLINK(x)"]
        assert all(s["link"].startswith("https://study.example.org/inquire/s/") for s in sessions)
        assert "evil" not in json.dumps(sessions)
        page = client.get(f"/r/{rtoken}").text
        assert 'action="/inquire/r/' in page  # the form posts under the proxy's path
        assert client.post(f"/r/{rtoken}/sessions", content=b"x" * 10_000).status_code in (400, 413)


def test_bodies_are_bounded_while_read_and_deep_json_is_a_400(study):
    store, _, token = study
    assert json_depth(b'{"a": "[[[[", "b": [[1]]}') == 3
    with TestClient(create_app(store)) as client:
        client.get(f"/s/{token}")
        deep = b"[" * 20_000 + b"]" * 20_000
        for route in ("answer", "preview"):
            reply = client.post(f"/s/{token}/{route}", content=deep, headers={"Content-Type": "application/json"})
            assert reply.status_code == 400 and "nested" in reply.json()["error"]


def _peak_rss(pid: int) -> int:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    raise AssertionError("no VmHWM")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc to read the server's memory")
def test_a_huge_body_is_refused_while_it_arrives_and_the_servers_memory_stays_bounded(tmp_path):
    """400 MB sent in chunks to the real server: a 413 after the first MAX_BODY bytes, and the
    server's peak memory grows by far less than the body (measured: under 5 MiB)."""
    import http.client
    import re
    import socket
    import time

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    log = tmp_path / "server.log"
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "inquire_opt.cli",
                "teach",
                "--db",
                str(tmp_path / "s.sqlite"),
                "--domain",
                "pizza",
                "-N",
                "12",
                "-M",
                "8",
                "--queries",
                "2",
                "--port",
                str(port),
                "--consent",
                "none",
            ],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
        )
    try:
        link = None
        for _ in range(600):
            found = re.findall(r"participant 0 .*: (http\S+)", log.read_text())
            if found:
                probe = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
                try:
                    probe.request("GET", "/favicon.ico")
                    probe.getresponse().read()
                    link = found[0]
                    break
                except OSError:
                    pass
                finally:
                    probe.close()
            time.sleep(0.05)
        assert link, log.read_text()
        before = _peak_rss(proc.pid)

        def chunks():
            for _ in range(400):
                yield b" " * (1 << 20)

        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        status = None
        try:
            conn.request(
                "POST",
                link.split(str(port), 1)[1] + "/answer",
                body=chunks(),
                encode_chunked=True,
                headers={"Content-Type": "application/json"},
            )
            status = conn.getresponse().status
        except (BrokenPipeError, ConnectionResetError):
            status = "closed"  # the server stopped reading: refused while it arrived
        finally:
            conn.close()
        grown = _peak_rss(proc.pid) - before
        print(f"refused with {status}; the server's peak memory grew by {grown / 2**20:.1f} MiB")
        assert status in (413, "closed")
        assert grown < 32 * (1 << 20), f"the server's peak memory grew by {grown / 2**20:.0f} MiB"
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_finished_session_says_so_the_favicon_exists_and_the_page_is_blind(study):
    store, _, token = study
    with TestClient(create_app(store, wait_seconds=30.0)) as client:
        page = client.get(f"/s/{token}").text
        assert "binary-only" not in page  # the participant does not see which agent asks
        assert client.get("/favicon.ico").status_code == 200
        # the page's icon is inline: no request outside a reverse proxy's path prefix
        assert 'href="/favicon.ico"' not in page and 'rel="icon" href="data:image/svg+xml;base64,' in page
        for k in (1, 2):
            client.get(f"/s/{token}")
            assert client.post(f"/s/{token}/answer", json={"query": k, "choice": 1}).status_code == 200
        client.get(f"/s/{token}")
    with TestClient(create_app(store)) as client:  # a new server: the session finished before it started
        status = client.get(f"/s/{token}/status").json()
        assert status["done"] and status["phase"] == "finished"


def test_a_correction_without_an_editor_shows_the_trajectory_to_improve(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    store.create_study("pe", study_config("parameter-estimation", agents=("corrections-only",), **SMALL))
    token = store.create_session("pe").token
    with TestClient(create_app(store)) as client:
        page = client.get(f"/s/{token}").text
        assert "<b>The robot's try</b>" in page and "better than the robot's try" in page


def _cli(*args, cwd, stdin=None):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    return subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "teach", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        cwd=cwd,
        input=stdin,
    )


def test_the_terminal_records_hold_the_answer_columns(tmp_path):
    done = _cli(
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
        str(tmp_path / "term"),
        cwd=tmp_path,
        stdin="a\ny\ns\nb\nn\n",
    )
    assert done.returncode == 0, done.stderr
    header = (tmp_path / "term" / "records.csv").read_text().splitlines()[0].split(",")
    for column in ("answer", "shown", "w_mean", "w_hat", "answer_phi"):
        assert column in header


def test_the_start_command_is_idempotent_and_checks_the_base_url(tmp_path, monkeypatch):
    from inquire_opt.teach import cli as teach_cli

    monkeypatch.setattr("uvicorn.run", lambda *a, **k: None)  # start, print the links, do not serve
    from inquire_opt.cli.parser import build_parser

    parser = build_parser()
    db = str(tmp_path / "s.sqlite")
    argv = [
        "teach",
        "--db",
        db,
        "--study",
        "s",
        "--domain",
        "pizza",
        "-N",
        "12",
        "-M",
        "8",
        "--queries",
        "2",
        "--sessions",
        "3",
    ]
    for _ in range(2):
        assert teach_cli.teach_command(parser.parse_args(argv)) == 0
    assert len(Store(db).sessions("s")) == 3
    bad = parser.parse_args([*argv, "--base-url", "study.example.org"])
    with pytest.raises(Exception, match="--base-url must be an http"):
        teach_cli.teach_command(bad)


def test_the_export_neutralises_formulas_and_counts_compute_time_from_the_previous_answer(study, tmp_path):
    import csv

    from inquire_opt.teach.export import export_study, safe_cell

    assert safe_cell('=HYPERLINK("x")') == '\'=HYPERLINK("x")' and safe_cell("p1") == "p1"
    store, rtoken, token = study
    store.create_session("pilot", '=HYPERLINK("http://x")')
    with TestClient(create_app(store, wait_seconds=30.0)) as client:
        for tok in [s.token for s in store.sessions("pilot")]:
            for k in (1, 2):
                client.get(f"/s/{tok}")
                assert client.post(f"/s/{tok}/answer", json={"query": k, "choice": k % 2}).status_code == 200
            client.get(f"/s/{tok}")
    folder, done, _ = export_study(store, "pilot", str(tmp_path / "export"))
    assert done == 2
    with open(tmp_path / "export" / "records.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["session_label"] for r in rows} == {"", '\'=HYPERLINK("http://x")'}
    assert all(r["compute_seconds"] == "" for r in rows if r["query"] == "1")
    assert all(float(r["compute_seconds"]) >= 0 for r in rows if r["query"] == "2")
    answers = (tmp_path / "export" / "answers.csv").read_text()
    assert ",=HYPERLINK" not in answers and "'=HYPERLINK" in answers


def test_a_study_with_consent_starts_with_it_and_ends_with_thanks_and_a_code(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    store.create_study("c", study_config("lander", agents=("binary-only",), **{**SMALL, "n_queries": 1}))
    store.set_texts(
        "c",
        {
            "consent": "I agree to <b>this</b>.",
            "completion_code": "XK-42",
            "hide_belief": True,
            "thanks": "Thanks a lot.",
        },
    )
    token = store.create_session("c").token
    with pytest.raises(Exception, match="unknown study text"):
        store.set_texts("c", {"consnet": "typo"})
    with TestClient(create_app(store, wait_seconds=60.0)) as client:
        page = client.get(f"/s/{token}").text
        assert 'id="consent"' in page and "I agree to &lt;b&gt;this&lt;/b&gt;." in page  # escaped
        assert "pad between the two flags" in page  # the default instructions: the lander's goal
        refused = client.post(f"/s/{token}/answer", json={"query": 1, "choice": 1})
        assert refused.status_code == 409 and "agree" in refused.json()["error"]
        assert client.post(f"/s/{token}/consent", follow_redirects=False).status_code == 303
        page = client.get(f"/s/{token}").text
        assert 'id="query"' in page and 'id="belief"' not in page  # hidden, as the study asks
        assert client.post(f"/s/{token}/answer", json={"query": 1, "choice": 1}).status_code == 200
        page = client.get(f"/s/{token}").text
        assert 'id="finished"' in page and "XK-42" in page and "Thanks a lot." in page
    assert store.consented(token) is not None


def test_the_start_command_sets_the_texts_and_keeps_them_on_a_rerun(tmp_path, monkeypatch):
    from inquire_opt.cli.parser import build_parser
    from inquire_opt.teach import cli as teach_cli

    monkeypatch.setattr("uvicorn.run", lambda *a, **k: None)
    consent = tmp_path / "consent.txt"
    consent.write_text("You agree to take part.\n", encoding="utf-8")
    db = str(tmp_path / "s.sqlite")
    base = ["teach", "--db", db, "--study", "t", "--domain", "pizza", "-N", "12", "-M", "8", "--queries", "2"]
    parser = build_parser()
    assert teach_cli.teach_command(parser.parse_args(base)) == 0
    assert Store(db).texts("t")["consent"].startswith("This study records")  # the default consent
    assert (
        teach_cli.teach_command(parser.parse_args([*base, "--consent", str(consent), "--completion-code", "Z9"])) == 0
    )
    assert teach_cli.teach_command(parser.parse_args(base)) == 0  # a rerun without them keeps them
    assert Store(db).texts("t") == {"consent": "You agree to take part.", "completion_code": "Z9", "practice": "auto"}
    assert teach_cli.teach_command(parser.parse_args([*base, "--consent", "none"])) == 0
    assert Store(db).texts("t")["consent"] == ""
    with pytest.raises(Exception, match="cannot read"):
        teach_cli.teach_command(parser.parse_args([*base, "--thanks", str(tmp_path / "missing.txt")]))
