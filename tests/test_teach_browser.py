"""The study app in real Chromium (Debian's /usr/bin/chromium driven by Playwright).

A whole study per domain (the linear system, pizza, Lunar Lander, parameter estimation and a
gymnasium environment): consent and instructions with an example, a practice question, every
kind of question the domain supports (the study's single-type agents are given to its
participants in turn, so each session asks one kind), answered and skipped.  The practice
question is recorded apart and changes no record; the linear system's demonstration is drawn by
dragging and by keys; two-choice questions answer by keys; the server is killed mid-session and
the session resumes at the same query with the records of an uninterrupted one; bad answers are
refused; two participants answer at once without reaching each other's session.  Screenshots
(1280 px and 390 px wide, palette PNGs) go to the test's folder, or to ``$INQUIRE_SCREENSHOTS``
when set (docs/teach/screens/ holds them).
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("INQUIRE_CHROMIUM", "/usr/bin/chromium")
if not os.path.exists(CHROMIUM):
    pytest.skip(f"browser tests need Chromium at {CHROMIUM} (apt-get install chromium)", allow_module_level=True)
sync_api = pytest.importorskip("playwright.sync_api", reason="browser tests need the playwright package")

SMALL = ["-N", "12", "-M", "8", "--tests", "1"]
#: every kind of question, one single-type agent each (a session per kind)
EVERY_KIND = (
    "demo-only",
    "preferences-only",
    "corrections-only",
    "binary-only",
    "weak-preferences-only",
    "rankings-only",
)
GYM = [
    "--domain",
    "gymnasium",
    "--domain-option",
    "env=Pendulum-v1",
    "--domain-option",
    "features=examples.pendulum:features",
    "--domain-option",
    "horizon=100",
    "--domain-option",
    "segments=5",
    "--domain-option",
    "pool_size=10",
    "--domain-option",
    "cem_iterations=1",
]
ROOT = Path(__file__).resolve().parents[1]
SINGLE = [
    "--agent",
    "preferences-only",
    "--agent",
    "binary-only",
    "--agent",
    "corrections-only",
    "--agent",
    "demo-only",
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``inquire-opt teach`` in a subprocess; ``links`` maps participant run -> URL."""

    def __init__(self, db: Path, *args: str, port: int | None = None) -> None:
        self.port = port or _free_port()
        env = {
            **os.environ,
            "OPENBLAS_NUM_THREADS": "1",
            "PYTHONWARNINGS": "ignore",
            "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
        }
        self.log = db.parent / f"server-{self.port}-{time.monotonic_ns()}.log"
        with open(self.log, "w") as out:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "inquire_opt.cli", "teach", "--db", str(db), "--port", str(self.port), *args],
                stdout=out,
                stderr=subprocess.STDOUT,
                text=True,
                env=env,
            )
        self.links: dict[int, str] = {}
        self.researcher = ""
        base = f"http://127.0.0.1:{self.port}/"
        for _ in range(600):
            text = self.log.read_text()
            self.researcher = (re.findall(r"researcher view: (\S+)", text) or [""])[0]
            self.links = {int(run): url for run, url in re.findall(r"participant (\d+) .*: (http\S+)", text)}
            try:
                urllib.request.urlopen(base, timeout=1).close()
                break
            except OSError:
                assert self.proc.poll() is None, f"the server stopped: {text}"
                time.sleep(0.05)
        assert self.links and self.researcher, f"the server printed no links: {self.log.read_text()}"

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


@pytest.fixture
def shots(tmp_path):
    folder = Path(os.environ.get("INQUIRE_SCREENSHOTS") or tmp_path / "screenshots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def _post(url: str, body: bytes | str) -> tuple[int, dict]:
    data = body.encode() if isinstance(body, str) else body
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"}, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"{}")


def _get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=30) as r:
        return json.loads(r.read())


def _shoot(page, shots: Path | None, name: str) -> None:
    """Screenshots of the page at 1280 px and 390 px wide (``NAME-desktop.png``, ``NAME-phone.png``),
    saved as palette PNGs (docs/teach/screens/ keeps each under 150 kB)."""
    if shots is None:
        return
    from PIL import Image

    size = page.viewport_size
    for label, (w, h) in (("desktop", (1280, 900)), ("phone", (390, 844))):
        page.set_viewport_size({"width": w, "height": h})
        page.wait_for_timeout(300)
        path = shots / f"{name}-{label}.png"
        page.screenshot(path=str(path), full_page=True)
        with Image.open(path) as im:
            small = im.convert("RGB").quantize(colors=96, method=Image.Quantize.MEDIANCUT)
        small.save(path, optimize=True)
    page.set_viewport_size(size)


def _wait_query(page, k: int | None = None, *, practice: bool = True, shots: Path | None = None, domain: str = ""):
    """Wait for a query page (query k when given) or the final page; (k, type, fingerprint) or None.
    The consent page is agreed to; a practice question is answered (``practice``) or returned as k = 0."""
    page.wait_for_selector("#query, #finished, #failed, #consent", timeout=60_000)
    if page.locator("#consent").count():  # the study's consent page comes first: agree
        _shoot(page, shots, f"{domain}-consent")
        with page.expect_navigation(timeout=30_000):
            page.click("#agree")
        page.wait_for_selector("#query, #finished, #failed", timeout=60_000)
    if practice and page.locator("#practice-note").count():  # the practice question: answered, then the real ones
        kind = page.locator("#query").get_attribute("data-interaction")
        _shoot(page, shots, f"{domain}-practice")
        _answer(page, domain or "lds", kind)
        return _wait_query(page, k, practice=False)
    if page.locator("#failed").count():
        raise AssertionError(page.inner_text("#failed"))
    if page.locator("#finished").count():
        return None
    main = page.locator("#query")
    got = int(main.get_attribute("data-k"))
    if k is not None:
        assert got == k
    return got, main.get_attribute("data-interaction"), main.get_attribute("data-fingerprint")


def _answer(page, domain: str, kind: str, shots: Path | None = None, step: int = 0) -> None:
    """Answer the shown query as a person would: click, drag, or move sliders and submit."""
    if shots is not None:
        page.screenshot(path=str(shots / f"{domain}-{kind}.png"), full_page=True)
    if page.locator("button.choice").count():  # a finite choice set (the generic widget)
        good = 1 if step % 2 == 0 else 0  # binary feedback: alternately good and not good
        click = f"#choice-{good if kind == 'binary' else 1}"
    elif page.locator("button.pick").count():  # a ranking: click them best first, then submit
        for i in range(page.locator("button.pick").count() - 1):
            page.click(f"button.pick >> nth={i}")
        click = "#order-submit"
    elif page.locator("button[data-answer*=alternative]").count():  # no editor: pick an alternative
        click = "button[data-answer*=alternative] >> nth=0"
    elif page.locator("#pizza-edit").count():  # the pizza: drag the topping
        box = page.locator("#pizza-edit").bounding_box()
        page.mouse.move(box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.45)
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] * 0.35, box["y"] + box["height"] * 0.5, steps=4)
        page.mouse.up()
        assert "from the nearest one" in page.inner_text("#point-text")
        click = "#submit"
    elif page.locator("svg.curve").count():  # the curve editor: drag a handle
        page.wait_for_function("document.body.dataset.ready === '1'", timeout=60_000)
        before = page.evaluate("document.body.dataset.previews || '0'")
        if kind == "correction" and page.locator("button.alt").count():
            page.click("button.alt >> nth=0")
            page.wait_for_function(f"(document.body.dataset.previews || '0') !== '{before}'", timeout=30_000)
            before = page.evaluate("document.body.dataset.previews || '0'")
        _drag_knot(page, 1, 0, 0.2 if step % 2 else 0.8)
        page.wait_for_function(f"(document.body.dataset.previews || '0') !== '{before}'", timeout=30_000)
        assert page.inner_text("#preview-summary")
        if shots is not None:
            page.screenshot(path=str(shots / f"{domain}-{kind}-preview.png"), full_page=True)
        click = "#submit"
    else:
        before = page.evaluate("document.body.dataset.previews || '0'")
        if kind == "correction" and page.locator("button.alt").count():
            page.click("button.alt >> nth=0")
        slider = page.locator("input.u").first
        slider.fill("0.5")
        page.wait_for_function(f"(document.body.dataset.previews || '0') !== '{before}'", timeout=30_000)
        assert page.inner_text("#preview-summary")
        if shots is not None:
            page.screenshot(path=str(shots / f"{domain}-{kind}-preview.png"), full_page=True)
        click = "#submit"
    with page.expect_navigation(timeout=30_000):  # the page reloads once the answer is saved
        page.click(click)


def _drag_knot(page, k: int, c: int, height: float) -> None:
    """Drag handle ``k`` of control ``c`` in the curve editor to ``height`` (0 bottom .. 1 top of the chart)."""
    knot = page.locator(f"circle.knot[data-k='{k}'][data-c='{c}']")
    knot.scroll_into_view_if_needed()
    box, chart = knot.bounding_box(), page.locator(f"#curve-{c}").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    top, bottom = chart["y"] + chart["height"] * 6 / 96, chart["y"] + chart["height"] * 80 / 96  # the plot's rows
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 2, bottom - height * (bottom - top), steps=5)
    page.mouse.up()


#: the domains of the whole-study test: the options of their studies
STUDY_DOMAINS = {
    "lds": ["--domain", "lds"],
    "pizza": ["--domain", "pizza"],
    "lander": ["--domain", "lander"],
    "parameter-estimation": ["--domain", "parameter-estimation"],
    "gymnasium": GYM,
}


@pytest.mark.slow
@pytest.mark.parametrize("domain", list(STUDY_DOMAINS))
def test_a_whole_study_asks_every_kind_of_question_on_every_domain(tmp_path, browser, domain):
    """Per domain, a study whose participants get one kind of question each (every kind the
    domain supports): consent with the instructions' example, the practice question, query 1
    answered (by keys where it is a choice), query 2 skipped, the thank-you page with its code;
    the researcher's export holds one practice answer per session apart from the records."""
    from inquire_opt.core.domain import make_domain

    options = STUDY_DOMAINS[domain]
    offered = make_domain(
        domain,
        **(
            {
                "env": "Pendulum-v1",
                "features": "examples.pendulum:features",
                "horizon": 100,
                "segments": 5,
                "pool_size": 10,
                "cem_iterations": 1,
            }
            if domain == "gymnasium"
            else {}
        ),
    ).supported_interactions
    agents = [
        a
        for a in EVERY_KIND
        if a.replace("-only", "")
        .replace("preferences", "preference")
        .replace("corrections", "correction")
        .replace("rankings", "ranking")
        .replace("demo", "demonstration")
        in offered
    ]
    shots = Path(os.environ["INQUIRE_SCREENSHOTS"]) if os.environ.get("INQUIRE_SCREENSHOTS") else None
    if shots:
        shots.mkdir(parents=True, exist_ok=True)
    db = tmp_path / "t.sqlite"
    server = Server(
        db,
        "--study",
        "whole",
        *options,
        *SMALL,
        "--queries",
        "2",
        *[x for a in agents for x in ("--agent", a)],
        "--sessions",
        str(len(agents)),
        "--completion-code",
        "DONE-7",
    )
    seen, practised = [], []
    try:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        for run, link in sorted(server.links.items()):
            page.goto(link)
            page.wait_for_selector("#consent", timeout=60_000)
            assert page.locator("#example .option").count() >= 1 and page.inner_text("#how-to-read")
            assert "practice question first" in page.inner_text("#consent")
            first = _wait_query(page, 0, practice=False, shots=shots if run == 0 else None, domain=domain)
            assert first[0] == 0 and page.locator("#practice-note").count() == 1
            assert "Practice question" in page.inner_text("#progress")
            practised.append(first[1])
            if run == 0:
                _shoot(page, shots, f"{domain}-practice")
            _answer(page, domain, first[1], step=1)
            _, kind, _ = _wait_query(page, 1, practice=False)
            seen.append(kind)
            text = page.inner_text("body").lower()
            internal = re.findall(
                r"\b(?:seeds?|frames?|steps?|inquire|\w+-only|lds|parameter-estimation|gymnasium|"
                r"trajector(?:y|ies)|segments?)\b",
                text,
            )
            assert not internal, f"{internal} on the {kind} page"
            _shoot(page, shots, f"{domain}-{kind}")
            if page.locator("button.choice").count() and kind != "binary":
                with page.expect_navigation(timeout=30_000):  # two-choice and other choice questions: a key
                    page.keyboard.press("1")
            else:
                _answer(page, domain, kind, step=1)
            _wait_query(page, 2, practice=False)
            with page.expect_navigation(timeout=30_000):
                page.click("#skip")
            assert _wait_query(page) is None
            assert page.inner_text("#completion-code") == "DONE-7"
            if run == 0:
                _shoot(page, shots, f"{domain}-thanks")
    finally:
        server.stop()
    kinds = {
        "demo-only": "demonstration",
        "preferences-only": "preference",
        "corrections-only": "correction",
        "binary-only": "binary",
        "weak-preferences-only": "weak-preference",
        "rankings-only": "ranking",
    }
    assert seen == [kinds[a] for a in agents] and practised == seen  # each practised the kind it is asked
    out = tmp_path / "export"
    done = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", "teach", "export", "whole", "--db", str(db), "--out", str(out)],
        capture_output=True,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)},
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    with open(out / "practice.csv", newline="") as fh:
        practice = list(csv.DictReader(fh))
    assert [r["interaction"] for r in practice] == seen
    rows = _records(out)
    assert sorted({r["query"] for r in rows}) == ["0", "1", "2"]  # the practice question is no record
    assert [r["skipped"] for r in rows if r["query"] == "2"] == ["1"] * len(agents)


def test_new_kinds_of_question_and_skips_in_the_browser(tmp_path, browser, shots, monkeypatch):
    """A type defined in a test module with no hooks (the generic widget: one button per choice),
    the weak preference (three buttons) and the ranking (the ordering widget), each answered
    once and skipped once."""
    monkeypatch.setenv("INQUIRE_TEST_TYPES", "1")  # tests/test_interaction_hooks.py registers its type
    server = Server(
        tmp_path / "t.sqlite",
        "--study",
        "new-types",
        "--domain",
        "pizza",
        *SMALL,
        "--queries",
        "2",
        "--plugin",
        "tests.test_interaction_hooks",
        "--agent",
        "best-of-three-test-only",
        "--agent",
        "weak-preferences-only",
        "--agent",
        "rankings-only",
        "--sessions",
        "3",
    )
    try:
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        seen = {}
        for _run, link in sorted(server.links.items()):
            page.goto(link)
            _, kind, _ = _wait_query(page, 1)
            seen[kind] = page.locator("button.choice").count(), page.locator("button.pick").count()
            page.screenshot(path=str(shots / f"pizza-{kind}.png"), full_page=True)
            _answer(page, "pizza", kind, step=1)
            _wait_query(page, 2)
            with page.expect_navigation(timeout=30_000):
                page.click("#skip")
            assert _wait_query(page) is None
        assert seen == {"best-of-three-test": (3, 0), "weak-preference": (3, 0), "ranking": (0, 3)}
        status = _get_json(server.researcher + "/sessions.json")
        assert [s["answered"] for s in status["sessions"]] == [2, 2, 2]
    finally:
        server.stop()
    db = tmp_path / "t.sqlite"
    out = tmp_path / "export"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "inquire_opt.cli",
            "teach",
            "--plugin",
            "tests.test_interaction_hooks",
            "export",
            "new-types",
            "--db",
            str(db),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    rows = _records(out)
    answered = [r for r in rows if r["query"] == "1"]
    skipped = [r for r in rows if r["query"] == "2"]
    assert len(answered) == len(skipped) == 3
    assert all(r["skipped"] == "1" and r["answer"] == "" for r in skipped)
    assert all(r["skipped"] == "" and r["answer"] != "" for r in answered)


def _records(folder: Path) -> list[dict]:
    with open(folder / "records.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for key in ("answer_seconds", "compute_seconds", "session_label"):
            r.pop(key)
    return rows


@pytest.mark.slow  # 25-65 s on 2 shared cores
def test_killed_server_resumes_the_same_query_with_identical_records(tmp_path, browser, shots):
    args = [*SMALL, "--domain", "lds", "--queries", "4", "--agent", "inquire", "--sessions", "1"]
    db = tmp_path / "t.sqlite"
    server = Server(db, "--study", "killed", *args)
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    try:
        page.goto(server.links[0])
        answered = []
        for k in (1, 2):
            _, kind, _ = _wait_query(page, k)
            _answer(page, "lds", kind, step=k)
            answered.append(kind)
        _, kind3, before = _wait_query(page, 3)
        server.kill()  # SIGKILL: no clean-up, mid-session
        server = Server(db, "--study", "killed", "--sessions", "0", port=server.port)  # served as it was made
        page.goto(server.links[0])  # the same link, a new process: replayed from the seed and the saved answers
        assert _wait_query(page, 3) == (3, kind3, before)
        for k in (3, 4):
            _, kind, _ = _wait_query(page, k)
            _answer(page, "lds", kind, step=k)
        assert _wait_query(page) is None
        # the same answers without interruption in a second study of the same configuration
        server.stop()
        server = Server(db, "--study", "uninterrupted", *args)
        page.goto(server.links[0])
        for k in (1, 2, 3, 4):
            _, kind, _ = _wait_query(page, k)
            _answer(page, "lds", kind, step=k)
        assert _wait_query(page) is None
    finally:
        server.stop()
    outs = []
    for study in ("killed", "uninterrupted"):
        out = tmp_path / study
        done = subprocess.run(
            [sys.executable, "-m", "inquire_opt.cli", "teach", "export", study, "--db", str(db), "--out", str(out)],
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONWARNINGS": "ignore"},
        )
        assert done.returncode == 0, done.stderr
        outs.append(_records(out))
    assert len(outs[0]) == 5 and outs[0] == outs[1]


@pytest.mark.slow  # 25-65 s on 2 shared cores
def test_bad_answers_are_refused_and_change_nothing(tmp_path, browser, shots):
    server = Server(
        tmp_path / "t.sqlite",
        "--study",
        "bad",
        "--domain",
        "lds",
        *SMALL,
        "--queries",
        "3",
        "--agent",
        "corrections-only",
        "--agent",
        "preferences-only",
        "--sessions",
        "2",
    )
    try:
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        for run, kind in ((0, "correction"), (1, "preference")):
            link = server.links[run]
            page.goto(link)
            k, shown, finger = _wait_query(page, 1)
            assert shown == kind
            cases = [
                ("{not json", 400),
                (json.dumps({"choice": 0}), 422),
                (json.dumps([1, 2]), 400),
                (json.dumps({"query": 1, "choice": 2}), 422),
                (json.dumps({"query": 1, "good": "yes"}), 422),
                (json.dumps({"query": 1, "controls": [[2.0] * 4] * 15}), 422),
                (json.dumps({"query": 1, "controls": [[0.0] * 4] * 14}), 422),
                (json.dumps({"query": 1, "controls": "left"}), 422),
                (json.dumps({"query": 2, "choice": 0}), 409),
                (json.dumps({"query": 0, "choice": 0}), 409),
            ]
            for body, code in cases:
                status, reply = _post(link + "/answer", body)
                assert status == code and reply["error"], (body, status, reply)
            assert _get_json(link + "/status")["answered"] == 0
            page.reload()
            assert _wait_query(page, 1) == (1, kind, finger)  # nothing changed
            if kind == "preference":  # a refused click in the page shows the message
                page.evaluate("send({choice: 5})")
                page.wait_for_function("document.getElementById('error').textContent.length > 0")
                page.screenshot(path=str(shots / "lds-refused-answer.png"), full_page=True)
            _answer(page, "lds", kind)
            _wait_query(page, 2)
            status, reply = _post(link + "/answer", json.dumps({"query": 1, "choice": 0}))  # a replayed old answer
            assert status == 409 and "old or repeated" in reply["error"]
            assert _get_json(link + "/status")["answered"] == 1
    finally:
        server.stop()


@pytest.mark.slow  # 25-65 s on 2 shared cores
def test_two_participants_at_once_reach_only_their_own_session(tmp_path, browser, shots):
    server = Server(
        tmp_path / "t.sqlite",
        "--study",
        "two",
        "--domain",
        "lander",
        *SMALL,
        "--queries",
        "2",
        "--agent",
        "preferences-only",
        "--sessions",
        "2",
    )
    try:
        a, b = browser.new_context().new_page(), browser.new_context().new_page()
        a.goto(server.links[0])
        b.goto(server.links[1])
        qa, qb = _wait_query(a, 1), _wait_query(b, 1)
        assert qa[2] != qb[2]  # different runs, different queries
        token_a, token_b = server.links[0].rsplit("/", 1)[1], server.links[1].rsplit("/", 1)[1]
        media_a = a.locator("img.lander").first.get_attribute("src")
        assert token_a in media_a
        with urllib.request.urlopen(server.links[0].rsplit("/s/", 1)[0] + media_a) as r:
            assert r.headers["Content-Type"] == "image/webp" and r.read(4) == b"RIFF"
        base = server.links[0].rsplit("/s/", 1)[0]
        for url in (
            base + media_a.replace(token_a, token_b),
            base + "/s/not-a-token",
            base + "/s/not-a-token/status",
            base + "/r/" + token_a,
            base + "/r/" + token_b + "/sessions.json",
        ):
            with pytest.raises(urllib.error.HTTPError) as err:
                urllib.request.urlopen(url)
            assert err.value.code == 404, url
        assert _post(base + "/s/not-a-token/answer", json.dumps({"query": 1, "choice": 0}))[0] == 404
        _answer(a, "lander", "preference", shots)
        assert _wait_query(a, 2)[0] == 2
        assert _get_json(server.links[1] + "/status")["answered"] == 0  # b's session did not move
        b.reload()
        assert _wait_query(b, 1) == qb
        _answer(b, "lander", "preference")
        _answer(a, "lander", "preference")
        assert _wait_query(b, 2)[0] == 2 and _wait_query(a) is None
        _answer(b, "lander", "preference")
        assert _wait_query(b) is None
    finally:
        server.stop()


def test_a_phone_sees_the_whole_question_answers_by_key_and_waits_for_pictures(tmp_path, browser, shots):
    server = Server(
        tmp_path / "t.sqlite",
        "--study",
        "phone",
        "--domain",
        "lander",
        *SMALL,
        "--queries",
        "2",
        "--agent",
        "preferences-only",
        "--sessions",
        "1",
    )
    try:
        page = browser.new_page(viewport={"width": 390, "height": 844}, device_scale_factor=2)
        page.goto(server.links[0])
        _wait_query(page, 1)
        page.wait_for_function("document.body.dataset.ready === '1'", timeout=60_000)  # the animations loaded
        assert page.evaluate("[...document.querySelectorAll('#query img')].every(i => i.complete)")
        width = page.evaluate("document.documentElement.scrollWidth")
        assert width <= 390, f"the page is {width} px wide on a 390 px phone"
        assert "A does it better" in page.inner_text("#query") and "seed" not in page.inner_text("#query")
        assert page.locator("#progressbar").count() == 1
        page.screenshot(path=str(shots / "lander-phone.png"), full_page=True)
        with page.expect_navigation(timeout=30_000):
            page.keyboard.press("2")  # the second choice, by key
        _wait_query(page, 2)
    finally:
        server.stop()
    rows = [r for r in _records_of(tmp_path / "t.sqlite", "phone")]
    assert rows


def _records_of(db: Path, study: str) -> list[dict]:
    from inquire_opt.teach.study import Store

    store = Store(db)
    return [a for s in store.sessions(study) for a in store.answers(s.token)]


def test_the_instructions_show_an_example_and_the_practice_question_comes_first(tmp_path, browser):
    """Consent with the instructions' example (a good and a poor way, and what a good answer is),
    then the practice question, answered by key 1 pressed twice (one answer: the second press
    finds the answer in flight), then the real questions by key 2; the practice answer is saved
    apart from the learner's answers (tests/test_teach.py checks that it changes no record)."""
    db = tmp_path / "t.sqlite"
    server = Server(
        db,
        "--study",
        "practised",
        "--domain",
        "lds",
        *SMALL,
        "--queries",
        "1",
        "--agent",
        "preferences-only",
        "--sessions",
        "1",
    )
    try:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(server.links[0])
        page.wait_for_selector("#consent", timeout=60_000)
        assert "bring all four to zero" in page.inner_text("#instructions")
        assert page.locator("#example-good svg.curves").count() == 1 and page.locator("#example-poor").count() == 1
        assert "a good answer is A" in page.inner_text("#good-answer")
        assert "practice question first" in page.inner_text("#practice-first")
        with page.expect_navigation(timeout=30_000):
            page.click("#agree")
        assert _wait_query(page, 0, practice=False)[:2] == (0, "preference")
        assert "does not count" in page.inner_text("#practice-note")
        assert "Practice question" in page.inner_text("#progress")
        assert page.inner_text("#choice-0") == "A does it better"
        assert page.inner_text("#keys") == "Keys: 1 for A does it better; 2 for B does it better."
        with page.expect_navigation(timeout=30_000):
            page.keyboard.press("1")
            page.keyboard.press("1")  # a second press while the first answer is in flight sends nothing
        assert _wait_query(page, 1, practice=False)[0] == 1
        assert _get_json(server.links[0] + "/status")["answered"] == 0
        with page.expect_navigation(timeout=30_000):
            page.keyboard.press("2")
        assert _wait_query(page) is None
    finally:
        server.stop()
    store = _store(db)
    token = store.sessions("practised")[0].token
    assert store.practice_answer(token)["answer"] == {"choice": 0}
    assert [a["answer"] for a in store.answers(token)] == [{"choice": 1}]


def test_the_linear_systems_demonstration_is_drawn_by_dragging_and_by_keys(tmp_path, browser):
    """The curve editor: 6 handles on each of the 4 pushes (no sliders); a handle dragged to the
    top of its chart is 1; another moved by the arrow keys; the controls sent are the editor's
    interpolation (:func:`~inquire_opt.teach.views.curve_controls`) of those handles, saved as
    the 15 x 4 array the demonstration's parse_answer reads."""
    import numpy as np

    from inquire_opt.teach.views import curve_controls

    db = tmp_path / "t.sqlite"
    server = Server(
        db,
        "--study",
        "drawn",
        "--domain",
        "lds",
        *SMALL,
        "--queries",
        "1",
        "--agent",
        "demo-only",
        "--sessions",
        "1",
        "--practice",
        "none",
        "--consent",
        "none",
    )
    try:
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(server.links[0])
        assert _wait_query(page, 1)[1] == "demonstration"
        page.wait_for_function("document.body.dataset.ready === '1'", timeout=60_000)
        assert page.locator("svg.curve").count() == 4 and page.locator("circle.knot").count() == 24
        assert page.locator("input.u").count() == 0
        before = page.evaluate("document.body.dataset.previews || '0'")
        _drag_knot(page, 0, 0, 1.2)  # beyond the top: held at 1
        page.wait_for_function(f"(document.body.dataset.previews || '0') !== '{before}'", timeout=30_000)
        assert page.get_attribute("circle.knot[data-k='0'][data-c='0']", "aria-valuenow") == "1.00"
        page.focus("circle.knot[data-k='2'][data-c='1']")
        for _ in range(4):
            page.keyboard.press("ArrowDown")
        assert page.get_attribute("circle.knot[data-k='2'][data-c='1']", "aria-valuenow") == "-0.40"
        page.keyboard.press("ArrowRight")  # the next handle
        assert page.evaluate("[document.activeElement.dataset.k, document.activeElement.dataset.c]") == ["3", "1"]
        page.keyboard.press("End")
        sent = page.evaluate("window.editorControls()")
        knots = np.zeros((6, 4))
        knots[0, 0], knots[2, 1], knots[3, 1] = 1.0, -0.4, 1.0
        np.testing.assert_allclose(sent, curve_controls(np.zeros((15, 4)), knots), atol=1.5e-3)
        assert sent[0][0] == 1.0 and sent[14][0] == 0.0
        page.wait_for_function("document.getElementById('preview-summary').textContent.includes('from the goal')")
        with page.expect_navigation(timeout=30_000):
            page.click("#submit")
        assert _wait_query(page) is None
    finally:
        server.stop()
    saved = _store(db).answers(_store(db).sessions("drawn")[0].token)
    assert saved[0]["answer"] == {"controls": sent}


def _store(db: Path):
    from inquire_opt.teach.study import Store

    return Store(db)
