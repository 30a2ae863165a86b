"""The study app's answer-to-next-query latency at the paper's N = 1000, M = 100, per domain.

One participant session per domain (INQUIRE over every type, so every kind of answer
occurs), answered by a script through the app's HTTP interface (Starlette's test client:
the same routes, checks, SQLite commits and page rendering as a browser gets).  For each
answer it measures

- ``next query``: from sending the answer to receiving the next query's page (the answer
  checked and committed, the belief updated, the next query selected, the page rendered);
- ``pictures``: fetching that page's animations (the lander's rendered frames; SVG
  pictures are inline, so 0 for the other domains);

and, once, the session start (the task's test states, the first sample set and query).
The scripted person takes ``--think`` seconds per answer (a person looks at the pictures
first), during which the app draws the next query state's sample set.

    python benchmarks/bench_teach.py [--domains lds,pizza,lander] [--queries 8] [-N 1000] [-M 100]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import warnings  # noqa: E402

import numpy as np  # noqa: E402

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # starlette's test client may warn about its httpx backend
    from starlette.testclient import TestClient  # noqa: E402

from inquire_opt.teach.app import create_app  # noqa: E402
from inquire_opt.teach.study import Store, study_config  # noqa: E402


def scripted(page: str, domain: str, k: int) -> dict:
    """An answer of the page's query type (what a person would send)."""
    kind = re.search(r'data-interaction="(\w+)"', page)[1]
    if kind == "preference":
        return {"query": k, "choice": k % 2}
    if kind == "binary":
        return {"query": k, "good": k % 2 == 0}
    if domain == "pizza":
        return {"query": k, "controls": [-4.0 + 0.3 * k, 1.0]}
    segments, channels = (15, 4) if domain == "lds" else (10, 2)
    return {"query": k, "controls": (np.full((segments, channels), 0.2)).tolist()}


def wait_query(client: TestClient, token: str, k: int) -> str:
    while True:
        page = client.get(f"/s/{token}").text
        if f'data-k="{k}"' in page or 'id="finished"' in page:
            return page
        if 'id="failed"' in page:
            raise RuntimeError(page)


def bench(domain: str, n: int, m: int, queries: int, think: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(Path(tmp) / "bench.sqlite")
        config = study_config(domain, agents=("inquire",), n_trajectories=n, n_weights=m, n_queries=queries,
                              n_test_states=1)
        store.create_study("bench", config)
        token = store.create_session("bench").token
        with TestClient(create_app(store, wait_seconds=0.5)) as client:
            t0 = time.perf_counter()
            page = wait_query(client, token, 1)
            start = time.perf_counter() - t0
            rows = []
            for k in range(1, queries + 1):
                kind = re.search(r'data-interaction="(\w+)"', page)[1]
                t0 = time.perf_counter()
                reply = client.post(f"/s/{token}/answer", json=scripted(page, domain, k))
                assert reply.status_code == 200, reply.text
                page = wait_query(client, token, k + 1)
                latency = time.perf_counter() - t0
                t1 = time.perf_counter()
                for src in re.findall(r'src="(/s/[^"]+\.webp)"', page):
                    assert client.get(src).status_code == 200
                pictures = time.perf_counter() - t1
                time.sleep(max(0.0, think - pictures))  # the person looks and decides (the pictures load meanwhile)
                rows.append((kind, latency, pictures))
            _, timing = store.results(token)
        store.close()
    # the learner's own share (run_unit's clock, when it keeps one per query): query k + 1's selection
    select = list(timing.get("query_select_seconds", []))[1:] + [float("nan")]
    update = list(timing.get("query_update_seconds", [float("nan")] * len(rows)))
    rows = [(kind, lat, pic, s, u) for (kind, lat, pic), s, u in zip(rows, select, update)]
    return {"domain": domain, "start": start, "rows": rows}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--domains", default="lds,pizza,lander")
    parser.add_argument("--queries", type=int, default=8)
    parser.add_argument("-N", type=int, default=1000)
    parser.add_argument("-M", type=int, default=100)
    parser.add_argument("--think", type=float, default=3.0,
                        help="seconds the scripted person takes per answer (the next sample set is drawn meanwhile)")
    args = parser.parse_args(argv)
    print(f"answer-to-next-query latency, N = {args.N}, M = {args.M}, {args.queries} answers per domain, "
          f"{args.think:g} s per answer ({os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f})")
    print("| domain | session start s | answer type (count) | next query s: median (max) | of which update / "
          "select s | pictures s: median |")
    print("|---|---:|---|---:|---:|---:|")
    for domain in args.domains.split(","):
        result = bench(domain, args.N, args.M, args.queries, args.think)
        by_kind: dict = {}
        for row in result["rows"]:
            by_kind.setdefault(row[0], []).append(row[1:])
        for i, (kind, values) in enumerate(sorted(by_kind.items())):
            lat, pic, sel, upd = ([v[j] for v in values] for j in range(4))
            start = f"{result['start']:.2f}" if i == 0 else ""
            print(f"| {domain if i == 0 else ''} | {start} | {kind} ({len(values)}) | {statistics.median(lat):.2f} "
                  f"({max(lat):.2f}) | {np.nanmedian(upd):.2f} / {np.nanmedian(sel):.2f} | {statistics.median(pic):.2f} |")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
