"""The study app's answer-to-next-query latency in Chromium, with and without speculation,
with the background work in worker processes or in the server's threads.

For each domain and kind of answer, one participant session (a single-type agent: every
answer of that kind) is answered in Chromium (Playwright, Debian's /usr/bin/chromium) on
the app served by uvicorn in this process, once per setting: speculation (the next query
computed for both answers of a two-answer question while the person looks) on or off
(``--modes``), times the background work (sample sets drawn ahead, the lander's animations)
in worker processes or in the server's own threads (``--background``).  The settings are
interleaved (their order alternates from one domain, kind and round to the next) on the same
seeds (the same queries), ``--rounds`` times.  For each answer it measures, from the click:

- ``visible``: the next query's page shown (its card in the DOM, visible);
- ``ready``: shown with its pictures loaded and the answer buttons enabled (the lander's
  animations load after the page);
- of which: the answer's POST until its reply, the next page's request (the page reloads)
  until its last byte, and from there to the paint (the browser's parsing and drawing);

and reports the median, the 95th percentile (linear interpolation) and the maximum, with the
session's speculation counters (hits / two-answer questions) and the load average.  The
scripted person takes ``--think`` seconds per answer after the page is ready (a person looks
at the pictures first); ``--think 0`` answers as fast as the page allows.

    python benchmarks/bench_teach.py [--domains lds,pizza,parameter-estimation] [--kinds preference,binary,...]
        [--queries 10] [-N 1000] [-M 100] [--think 2.5] [--modes on,off] [--background processes,threads]
        [--rounds 1]
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from inquire_opt.teach.app import create_app  # noqa: E402
from inquire_opt.teach.study import Store, study_config  # noqa: E402

CHROMIUM = os.environ.get("INQUIRE_CHROMIUM", "/usr/bin/chromium")
AGENTS = {
    "preference": "preferences-only",
    "binary": "binary-only",
    "demonstration": "demo-only",
    "correction": "corrections-only",
}


class Server:
    """The app over ``store`` served by uvicorn on a thread (``speculate`` on or off, the
    ``background`` work in processes or threads)."""

    def __init__(self, store: Store, speculate: bool, ahead: int, background: str = "processes") -> None:
        import uvicorn

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        self.base = f"http://127.0.0.1:{self.port}"
        app = create_app(
            store, base_url=self.base, speculate=speculate, wait_seconds=2.0, ahead=ahead, background=background
        )
        self.server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning"))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        while not self.server.started:
            time.sleep(0.02)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(10)


def answer(page, kind: str, k: int) -> str:
    """Prepare the answer of the shown query (a person's first reasonable answer) and return
    the selector of the button that sends it."""
    if page.locator("button.choice").count():
        return f"#choice-{(k * 7 // 3) % 2}"
    if page.locator("button[data-answer*=alternative]").count():  # no editor: pick an alternative
        return "button[data-answer*=alternative] >> nth=0"
    if page.locator("#pizza-edit").count():  # the pizza: place the topping by dragging it
        box = page.locator("#pizza-edit").bounding_box()
        x, y = box["x"] + box["width"] * (0.3 + 0.04 * (k % 5)), box["y"] + box["height"] * 0.45
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + 0.05 * box["width"], y + 0.05 * box["height"], steps=4)
        page.mouse.up()
        return "#submit"
    if kind == "correction" and page.locator("button.alt").count():  # start from an alternative
        before = page.evaluate("document.body.dataset.previews || '0'")
        page.click("button.alt >> nth=0")
        page.wait_for_function(f"(document.body.dataset.previews || '0') !== '{before}'", timeout=60_000)
    return "#submit"


#: in every page: the time of a click (kept across the reload), of the page's first contentful
#: paint and of its answer buttons' enabling, on the browser's own clock (ms since the epoch)
MARKS = """
const now = () => performance.timeOrigin + performance.now();
document.addEventListener("click", () => { sessionStorage.clicked = now(); }, true);
const fetch0 = window.fetch;  // when the answer's reply came (the page then reloads)
window.fetch = async (...a) => { const r = await fetch0(...a);
  if (String(a[0]).endsWith("/answer")) sessionStorage.answered = now(); return r; };
window.__ready = null;
new MutationObserver(() => {
  if (window.__ready === null && document.body && document.body.dataset.ready === "1")
    window.__ready = performance.timeOrigin + performance.now();
}).observe(document, {subtree: true, childList: true, attributes: true});
"""
SINCE_CLICK = """() => {
  const paint = performance.getEntriesByName("first-contentful-paint")[0];
  if (!paint || window.__ready === null) return null;
  const t0 = +sessionStorage.clicked;
  const shown = performance.timeOrigin + paint.startTime, nav = performance.getEntriesByType("navigation")[0];
  const sent = +sessionStorage.answered, got = performance.timeOrigin + nav.responseEnd;
  return [(shown - t0) / 1000, (Math.max(shown, window.__ready) - t0) / 1000,
          (sent - t0) / 1000, (got - sent) / 1000, (shown - got) / 1000];
}"""


def session(browser, link: str, kind: str, queries: int, think: float, head_start: float = 0.0) -> list:
    """(visible, ready, answer, page, paint) seconds after each answer but the last, on the
    browser's clock: from the click to the next query page's first contentful paint, and to
    that or its answer buttons' enabling, whichever is later; of which the answer's POST (the
    reply), the next page's request until its last byte, and its parsing until the paint."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.add_init_script(MARKS)
    page.goto(link)
    page.wait_for_selector('main#query[data-k="1"]', timeout=600_000)
    time.sleep(head_start)  # the instructions and practice question a real session begins with
    rows = []
    for k in range(1, queries + 1):
        page.wait_for_function("document.body.dataset.ready === '1'", timeout=600_000)
        time.sleep(think)  # the person looks and decides
        button = answer(page, kind, k)
        page.click(button)
        nxt = f'main#query[data-k="{k + 1}"]' if k < queries else "#finished"
        page.wait_for_selector(f"{nxt}, #error:not(:empty)", state="visible", timeout=600_000)
        error = page.locator("#error").count() and page.inner_text("#error")
        if error:
            raise RuntimeError(f"the page refused the answer to query {k}: {error}")
        if k < queries:
            rows.append(tuple(page.wait_for_function(SINCE_CLICK, timeout=600_000).json_value()))
    page.close()
    return rows


def stats(values: list[float]) -> str:
    v = np.asarray(values)
    return f"{np.median(v):.2f} | {np.percentile(v, 95):.2f} | {v.max():.2f}"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--domains", default="lds,pizza,parameter-estimation")
    parser.add_argument(
        "--kinds",
        default="preference,binary,demonstration,correction",
        help="kinds of answer (a domain without one skips it)",
    )
    parser.add_argument("--queries", type=int, default=10)
    parser.add_argument("-N", type=int, default=1000)
    parser.add_argument("-M", type=int, default=100)
    parser.add_argument(
        "--think",
        type=float,
        default=2.5,
        help="seconds the scripted person looks before answering (0: as fast as the page allows)",
    )
    parser.add_argument("--modes", default="on,off", help="speculation on, off or both (interleaved)")
    parser.add_argument(
        "--background",
        default="processes",
        help="where sample sets and animations are made: processes, threads or both (interleaved)",
    )
    parser.add_argument("--rounds", type=int, default=1, help="sessions per domain, kind and setting")
    parser.add_argument("--ahead", type=int, default=3, help="sample sets a session draws ahead in the background")
    parser.add_argument(
        "--head-start",
        type=float,
        default=0.0,
        help="seconds between query 1 shown and its answer (reading the instructions)",
    )
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from playwright.sync_api import sync_playwright

    from inquire_opt.core.domain import make_domain

    settings = [(bg.strip(), m.strip() == "on") for bg in args.background.split(",") for m in args.modes.split(",")]
    print(
        f"click-to-next-query latency in Chromium, N = {args.N}, M = {args.M}, {args.queries} answers per session "
        f"({args.queries - 1} measured), think {args.think:g} s, {args.ahead} sample sets ahead, head start "
        f"{args.head_start:g} s, {args.rounds} round(s); {os.cpu_count()} cores, load average "
        f"{' '.join(f'{x:.1f}' for x in os.getloadavg())} at the start"
    )
    print(
        "| domain | answer | background | speculation | visible s: median | p95 | max | ready s: median | p95 | max | "
        "of which POST / page / paint: medians | branch hits | load |"
    )
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    sys.stdout.flush()
    pooled: dict = {setting: [] for setting in settings}  # every round's rows, for the summary
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        stores = {st: Store(Path(tmp) / f"bench-{st[0]}-{st[1]}.sqlite") for st in settings}
        servers = {st: Server(stores[st], st[1], args.ahead, st[0]) for st in settings}
        try:
            turn = 0
            for r in range(args.rounds):
                for domain in args.domains.split(","):
                    offered = make_domain(domain).supported_interactions
                    for kind in [k for k in args.kinds.split(",") if k in offered]:
                        order = settings if turn % 2 == 0 else settings[::-1]
                        turn += 1
                        for st in order:
                            rows, hits = _one_session(browser, stores[st], servers[st], domain, kind, r, args)
                            pooled[st].append((domain, kind, rows))
                            print(
                                f"| {domain} | {kind} | {st[0]} | {'on' if st[1] else 'off'} | "
                                f"{stats([x[0] for x in rows])} | {stats([x[1] for x in rows])} | "
                                f"{' / '.join(f'{np.median([x[j] for x in rows]):.2f}' for j in (2, 3, 4))} | "
                                f"{hits} | {os.getloadavg()[0]:.1f} |"
                            )
                            sys.stdout.flush()
        finally:
            for server in servers.values():
                server.stop()
            browser.close()
    if args.rounds > 1:
        _summary(pooled, args.rounds)
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


def _summary(pooled: dict, rounds: int) -> None:
    """Every round's answers together, per domain, kind and setting."""
    print(f"\nall {rounds} rounds together (every measured answer of each domain, kind and setting):")
    print(
        "| domain | answer | background | speculation | answers | visible s: median | p95 | max | ready s: median | p95 | max |"
    )
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for st, runs in pooled.items():
        for domain, kind in dict.fromkeys((d, k) for d, k, _ in runs):
            rows = [x for d, k, rs in runs if (d, k) == (domain, kind) for x in rs]
            print(
                f"| {domain} | {kind} | {st[0]} | {'on' if st[1] else 'off'} | {len(rows)} | "
                f"{stats([x[0] for x in rows])} | {stats([x[1] for x in rows])} |"
            )


def _one_session(browser, store: Store, server: Server, domain: str, kind: str, r: int, args) -> tuple[list, str]:
    """One session of ``domain`` answered by ``kind`` in round ``r``: its rows and branch hits."""
    name = f"{domain}-{kind}-{r}"
    config = study_config(
        domain, agents=(AGENTS[kind],), n_trajectories=args.N, n_weights=args.M, n_queries=args.queries, n_test_states=1
    )
    store.create_study(name, config)
    token = store.create_session(name).token
    rows = session(browser, f"{server.base}/s/{token}", kind, args.queries, args.think, args.head_start)
    for _ in range(600):  # the session's timing is saved when its thread ends
        done = store.results(token)
        if done:
            break
        time.sleep(0.1)
    timing = done[1] if done else {}
    hits = f"{timing.get('speculation_select_hits', 0)} / {args.queries - 1}" if "speculation_hits" in timing else "-"
    return rows, hits


if __name__ == "__main__":
    raise SystemExit(main())
