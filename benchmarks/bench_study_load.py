"""Many participants at once: the study app under a class-sized load on 127.0.0.1.

``inquire-opt teach`` runs as a real server (uvicorn, a subprocess) with one session per
participant; each simulated participant is a thread that arrives at a random time, reads
each question's page, thinks 1-3 s as a person would (seeded), answers through
``POST /answer`` as the page's script does, and reads the next page.  Measured per answer:

- ``answer``: the ``POST /answer`` round trip (the answer checked and committed to SQLite);
- ``next question``: from sending the answer to holding the next question's page (or the
  thank-you page): what the person waits, the learner's update and selection included.

Afterwards every answer the server acknowledged is looked up in the database (the same
``k`` and payload): ``lost`` counts those missing, and must be 0.  The server's peak memory
(VmHWM) is read from ``/proc``.

    python benchmarks/bench_study_load.py [--participants 20] [--answers 5] [--think 1,3] [-N 50] [-M 16]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

__all__ = ["run_load", "summary_text"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _peak_rss(pid: int) -> int | None:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _get(url: str) -> str:
    with urllib.request.urlopen(url, timeout=120) as r:
        return r.read().decode("utf-8")


def _post(url: str, payload: dict) -> int:
    req = urllib.request.Request(
        url, data=json.dumps(payload).encode(), method="POST", headers={"Content-Type": "application/json"}
    )
    try:
        with urllib.request.urlopen(req, timeout=120) as r:
            r.read()
            return r.status
    except urllib.error.HTTPError as exc:
        return exc.code


def _question(link: str, deadline: float) -> tuple[int | None, str]:
    """Read pages until a question (its k) or the thank-you page (None) arrives."""
    while time.monotonic() < deadline:
        page = _get(link)
        if 'id="finished"' in page:
            return None, page
        found = re.search(r'id="query"[^>]*data-k="(\d+)"', page)
        if found:
            return int(found.group(1)), page
        if 'id="failed"' in page:
            raise RuntimeError(f"a session failed: {link}")
        time.sleep(0.2)  # the wait page: the robot is still computing
    raise TimeoutError(f"no question within the time limit: {link}")


def _participant(
    link: str, rng: random.Random, think: tuple[float, float], arrive: float, deadline: float, out: dict
) -> None:
    time.sleep(arrive)
    acked, answer_ms, next_ms = [], [], []
    try:
        k, _ = _question(link, deadline)
        while k is not None:
            time.sleep(rng.uniform(*think))
            payload = {"query": k, "choice": rng.randrange(2)}
            sent = time.perf_counter()
            status = _post(link + "/answer", payload)
            answer_ms.append(1000 * (time.perf_counter() - sent))
            if status != 200:
                raise RuntimeError(f"answer {k} refused with {status}")
            if k >= 1:  # k = 0: a practice question, kept apart from the answers
                acked.append((k, {"choice": payload["choice"]}))
            k, _ = _question(link, deadline)
            next_ms.append(1000 * (time.perf_counter() - sent))
    except Exception as exc:  # noqa: BLE001 - reported with the results
        out["error"] = f"{type(exc).__name__}: {exc}"
    out.update(acked=acked, answer_ms=answer_ms, next_ms=next_ms)


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))] if ordered else float("nan")


def run_load(
    *,
    participants: int = 20,
    answers: int = 5,
    think: tuple[float, float] = (1.0, 3.0),
    arrival: float = 3.0,
    n_trajectories: int = 50,
    n_weights: int = 16,
    domain: str = "pizza",
    seed: int = 0,
    time_limit: float = 300.0,
    folder: str | Path | None = None,
) -> dict:
    """Run the load; returns the measurements (see the module's docstring)."""
    from inquire_opt.teach.study import Store

    tmp = tempfile.TemporaryDirectory(prefix="inquire-load-") if folder is None else None
    folder = Path(folder or tmp.name)
    db, port = folder / "load.sqlite", _free_port()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    log = folder / "server.log"
    cmd = [
        sys.executable,
        "-m",
        "inquire_opt.cli",
        "teach",
        "--db",
        str(db),
        "--study",
        "load",
        "--domain",
        domain,
        "-N",
        str(n_trajectories),
        "-M",
        str(n_weights),
        "--queries",
        str(answers),
        "--tests",
        "1",
        "--agent",
        "binary-only",
        "--agent",
        "preferences-only",
        "--sessions",
        str(participants),
        "--consent",
        "none",
        "--seed",
        str(seed),
        "--port",
        str(port),
    ]
    with open(log, "w") as fh:
        proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env)
    try:
        links: dict[int, str] = {}
        for _ in range(1200):
            links = {int(r): u for r, u in re.findall(r"participant (\d+) .*: (http\S+)", log.read_text())}
            if len(links) == participants:
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/favicon.ico", timeout=1).close()
                    break
                except OSError:
                    pass
            if proc.poll() is not None:
                raise RuntimeError(f"the server stopped: {log.read_text()}")
            time.sleep(0.05)
        rss_start = _peak_rss(proc.pid)
        load_start = os.getloadavg()[0]
        rng = random.Random(seed)
        results = [dict() for _ in range(participants)]
        started = time.monotonic()
        deadline = started + time_limit
        threads = [
            threading.Thread(
                target=_participant,
                args=(links[r], random.Random(rng.random()), think, rng.uniform(0, arrival), deadline, results[r]),
            )
            for r in range(participants)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join(max(1.0, deadline - time.monotonic() + 5))
        wall = time.monotonic() - started
        load_end = os.getloadavg()[0]
        rss_peak = _peak_rss(proc.pid)
    finally:
        proc.terminate()
        proc.wait(15)
    store = Store(db)
    lost = acked = 0
    by_run = {s.run: s for s in store.sessions("load")}
    for run, res in enumerate(results):
        saved = {a["k"]: a["answer"] for a in store.answers(by_run[run].token)}
        for k, payload in res.get("acked", []):
            acked += 1
            lost += saved.get(k) != payload
    store.close()
    answer_ms = [x for r in results for x in r.get("answer_ms", [])]
    next_ms = [x for r in results for x in r.get("next_ms", [])]
    out = {
        "participants": participants,
        "answers_per_participant": answers,
        "think_seconds": list(think),
        "domain": domain,
        "N": n_trajectories,
        "M": n_weights,
        "acknowledged": acked,
        "lost": lost,
        "errors": [r["error"] for r in results if "error" in r],
        "wall_seconds": round(wall, 1),
        "answer_ms": {"median": statistics.median(answer_ms), "p95": _pct(answer_ms, 0.95), "max": max(answer_ms)}
        if answer_ms
        else None,
        "next_question_ms": {"median": statistics.median(next_ms), "p95": _pct(next_ms, 0.95), "max": max(next_ms)}
        if next_ms
        else None,
        "load_average": [round(load_start, 1), round(load_end, 1)],
        "cpus": os.cpu_count(),
        "server_peak_rss_mib": {
            "start": rss_start and round(rss_start / 2**20, 1),
            "end": rss_peak and round(rss_peak / 2**20, 1),
        },
    }
    if tmp is not None:
        tmp.cleanup()
    return out


def summary_text(r: dict) -> str:
    a, n = r["answer_ms"] or {}, r["next_question_ms"] or {}
    return "\n".join(
        [
            f"{r['participants']} participants x {r['answers_per_participant']} answers, think "
            f"{r['think_seconds'][0]:g}-{r['think_seconds'][1]:g} s, {r['domain']} N={r['N']} M={r['M']}, "
            f"agents binary-only / preferences-only, one server on 127.0.0.1",
            f"answers acknowledged {r['acknowledged']}, lost {r['lost']}, errors {len(r['errors'])}; "
            f"wall {r['wall_seconds']} s",
            f"POST /answer   median {a.get('median', float('nan')):7.1f} ms  p95 {a.get('p95', float('nan')):7.1f} ms  "
            f"max {a.get('max', float('nan')):7.1f} ms",
            f"next question  median {n.get('median', float('nan')):7.1f} ms  p95 {n.get('p95', float('nan')):7.1f} ms  "
            f"max {n.get('max', float('nan')):7.1f} ms",
            f"server peak RSS {r['server_peak_rss_mib']['start']} MiB before the participants, "
            f"{r['server_peak_rss_mib']['end']} MiB after; machine load average {r['load_average'][0]} -> "
            f"{r['load_average'][1]} on {r['cpus']} CPUs (other work shares them: latency grows with it)",
        ]
        + [f"error: {e}" for e in r["errors"]]
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--participants", type=int, default=20)
    parser.add_argument("--answers", type=int, default=5, help="K, answers per participant")
    parser.add_argument("--think", default="1,3", help="think time per answer, MIN,MAX seconds")
    parser.add_argument("-N", type=int, default=50)
    parser.add_argument("-M", type=int, default=16)
    parser.add_argument("--domain", default="pizza")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-limit", type=float, default=300.0)
    parser.add_argument("--out", default=None, help="also write the summary to this file")
    args = parser.parse_args(argv)
    lo, hi = (float(x) for x in args.think.split(","))
    result = run_load(
        participants=args.participants,
        answers=args.answers,
        think=(lo, hi),
        n_trajectories=args.N,
        n_weights=args.M,
        domain=args.domain,
        seed=args.seed,
        time_limit=args.time_limit,
    )
    text = summary_text(result)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(
            f"$ python benchmarks/bench_study_load.py {' '.join(argv or sys.argv[1:])}\n"
            f"{text}\n\n{json.dumps(result, indent=1)}\n",
            encoding="utf-8",
        )
    return 0 if result["lost"] == 0 and not result["errors"] else 1


if __name__ == "__main__":
    sys.exit(main())
