"""The study app behind a reverse proxy on a public base URL with a path prefix.

A tiny threaded HTTP proxy stands in for nginx: it serves ``/inquire/...`` and forwards to
the app on 127.0.0.1, either stripping the prefix (nginx ``proxy_pass http://app/;``) or
passing the path on as it came (``proxy_pass http://app;``), and it forwards the client's
Host header (``proxy_set_header Host $host``), so a forged Host reaches the app.  Links,
redirects and the pages' own requests must all go through the proxy's address.
"""

from __future__ import annotations

import http.client
import http.server
import os
import re
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

CHROMIUM = os.environ.get("INQUIRE_CHROMIUM", "/usr/bin/chromium")
PREFIX = "/inquire"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Proxy:
    """Forward ``PREFIX/...`` to ``127.0.0.1:upstream``; anything else is the proxy's own 404."""

    def __init__(self, port: int, upstream: int, strip: bool) -> None:
        self.hits: list[str] = []
        proxy = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def _forward(self):
                proxy.hits.append(self.path)
                if not (self.path == PREFIX or self.path.startswith(PREFIX + "/")):
                    self.send_error(404, "not the study's path")
                    return
                path = (self.path[len(PREFIX) :] or "/") if strip else self.path
                length = int(self.headers.get("Content-Length") or 0)
                body = self.rfile.read(length) if length else None
                conn = http.client.HTTPConnection("127.0.0.1", upstream, timeout=60)
                headers = {k: v for k, v in self.headers.items() if k.lower() not in ("connection", "content-length")}
                headers["X-Forwarded-Proto"] = "https"
                conn.request(self.command, path, body=body, headers=headers)
                reply = conn.getresponse()
                data = reply.read()
                self.send_response(reply.status)
                for k, v in reply.getheaders():
                    if k.lower() not in ("transfer-encoding", "connection", "content-length"):
                        self.send_header(k, v)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)
                conn.close()

            do_GET = do_POST = _forward

        self.port = port
        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def served(tmp_path):
    """The app (a real server) on 127.0.0.1 with --base-url http://127.0.0.1:PROXY/inquire."""
    proxy_port = _free_port()
    app_port = _free_port()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    log = tmp_path / "server.log"
    base = f"http://127.0.0.1:{proxy_port}{PREFIX}"
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "inquire_opt.cli",
                "teach",
                "--db",
                str(tmp_path / "s.sqlite"),
                "--study",
                "p",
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
                str(app_port),
                "--base-url",
                base,
            ],
            stdout=out,
            stderr=subprocess.STDOUT,
            env=env,
        )
    try:
        for _ in range(600):
            if "participant 0" in log.read_text():
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{app_port}/favicon.ico", timeout=1).close()
                    break
                except OSError:
                    pass
            assert proc.poll() is None, log.read_text()
            time.sleep(0.05)
        text = log.read_text()
        yield {
            "base": base,
            "proxy_port": proxy_port,
            "app_port": app_port,
            "researcher": re.findall(r"researcher view: (\S+)", text)[0],
            "link": re.findall(r"participant 0 .*: (http\S+)", text)[0],
        }
    finally:
        proc.terminate()
        proc.wait(10)


@pytest.mark.parametrize("strip", [True, False], ids=["proxy-strips-the-prefix", "proxy-keeps-the-path"])
def test_links_redirects_and_answers_go_through_the_proxy(served, strip):
    base = served["base"]
    assert served["link"].startswith(base + "/s/") and served["researcher"].startswith(base + "/r/")
    proxy = Proxy(served["proxy_port"], served["app_port"], strip)
    try:
        forged = {"Host": "evil.example.com"}
        req = urllib.request.Request(served["researcher"] + "/sessions.json", headers=forged)
        with urllib.request.urlopen(req, timeout=30) as r:
            body = r.read().decode()
        assert "evil" not in body and body.count(base + "/s/") == 1
        # a new session through the proxy: the redirect names the proxy's address, not the Host sent
        conn = http.client.HTTPConnection("127.0.0.1", served["proxy_port"], timeout=30)
        conn.request(
            "POST",
            served["researcher"].split(str(served["proxy_port"]), 1)[1] + "/sessions",
            body="label=late&count=1",
            headers={**forged, "Content-Type": "application/x-www-form-urlencoded"},
        )
        reply = conn.getresponse()
        reply.read()
        assert reply.status == 303 and reply.getheader("Location") == served["researcher"]
        conn.close()
        page = urllib.request.urlopen(served["link"], timeout=60).read().decode()
        assert f'"{PREFIX}/s/' in page  # the page's own requests start with the prefix
        assert all(h.startswith(PREFIX) for h in proxy.hits), proxy.hits
    finally:
        proxy.close()


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="needs Chromium")
def test_a_participant_answers_through_the_proxy_in_chromium(served):
    sync_api = pytest.importorskip("playwright.sync_api")
    proxy = Proxy(served["proxy_port"], served["app_port"], strip=True)
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
            try:
                page = browser.new_page()
                page.goto(served["link"])
                answered = 0
                for _ in range(4):  # a practice question (query 0) may come first
                    page.wait_for_selector("#query:not(.loading) button.choice, #finished", timeout=60_000)
                    if page.locator("#finished").count():
                        break
                    k = int(page.get_attribute("#query", "data-k"))
                    with page.expect_navigation():
                        page.click("button.choice >> nth=0")
                    answered += k >= 1
                assert page.locator("#finished").count() and answered == 2
                page.goto(served["researcher"])
                page.wait_for_selector('tr.session[data-state="finished"]', timeout=20_000)
            finally:
                browser.close()
        answer_posts = [h for h in proxy.hits if h.endswith("/answer")]
        assert len(answer_posts) >= 2 and all(h.startswith(PREFIX + "/s/") for h in answer_posts)
    finally:
        proxy.close()
