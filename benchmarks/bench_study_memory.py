"""The study app's memory under bad bodies: the server's peak RSS while it is sent oversize and
deeply nested requests (the limits of :mod:`inquire_opt.teach.bodies`: 64 KiB, depth 8).

One real server (``inquire-opt teach``, a subprocess); its peak resident memory (``VmHWM``
from ``/proc``) is read after the session's first page (the baseline) and after each wave:

- ``huge``: bodies of ``--huge-mib`` MiB sent in 1 MiB chunks (no Content-Length), several
  at once, to ``/answer``;
- ``declared``: a Content-Length of 10 GB with a small body;
- ``deep``: JSON nested 30,000 levels (inside the size limit: 60 KB) to ``/answer`` and
  ``/preview``, many times;
- ``form``: a 1 MiB researcher form.

    python benchmarks/bench_study_memory.py [--huge-mib 400] [--parallel 4] [--deep 200]
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["measure_memory"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _peak_rss(pid: int) -> int:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmHWM in /proc")


def _send(port: int, path: str, body, headers: dict) -> object:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    try:
        conn.request("POST", path, body=body, headers=headers, encode_chunked=not isinstance(body, (bytes, str)))
        reply = conn.getresponse()
        reply.read()
        return reply.status
    except (BrokenPipeError, ConnectionResetError):
        return "closed"  # the server stopped reading: refused while it arrived
    finally:
        conn.close()


def measure_memory(*, huge_mib: int = 400, parallel: int = 4, deep: int = 200, folder=None) -> dict:
    tmp = tempfile.TemporaryDirectory(prefix="inquire-memory-") if folder is None else None
    folder = Path(folder or tmp.name)
    port = _free_port()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONWARNINGS": "ignore"}
    log = folder / "server.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "inquire_opt.cli",
                "teach",
                "--db",
                str(folder / "m.sqlite"),
                "--domain",
                "pizza",
                "-N",
                "12",
                "-M",
                "8",
                "--queries",
                "2",
                "--consent",
                "none",
                "--port",
                str(port),
            ],
            stdout=fh,
            stderr=subprocess.STDOUT,
            env=env,
        )
    try:
        link = rlink = None
        for _ in range(1200):
            text = log.read_text()
            found, rfound = (
                re.findall(r"participant 0 .*: (http\S+)", text),
                re.findall(r"researcher view: (\S+)", text),
            )
            if found and rfound:
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
                try:
                    conn.request("GET", found[0].split(str(port), 1)[1])
                    conn.getresponse().read()
                    link, rlink = found[0].split(str(port), 1)[1], rfound[0].split(str(port), 1)[1]
                    break
                except OSError:
                    pass
                finally:
                    conn.close()
            if proc.poll() is not None:
                raise RuntimeError(f"the server stopped: {text}")
            time.sleep(0.05)
        time.sleep(1.0)  # the session's first query is computed
        base = _peak_rss(proc.pid)
        out: dict = {"baseline_mib": round(base / 2**20, 1), "waves": []}
        json_headers = {"Content-Type": "application/json"}

        def wave(name: str, run) -> None:
            started = time.perf_counter()
            statuses = run()
            out["waves"].append(
                {
                    "wave": name,
                    "statuses": sorted({str(s) for s in statuses}),
                    "peak_growth_mib": round((_peak_rss(proc.pid) - base) / 2**20, 1),
                    "seconds": round(time.perf_counter() - started, 1),
                }
            )

        def huge():
            statuses = [None] * parallel

            def one(i):
                statuses[i] = _send(port, link + "/answer", (b" " * (1 << 20) for _ in range(huge_mib)), json_headers)

            threads = [threading.Thread(target=one, args=(i,)) for i in range(parallel)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            return statuses

        def declared():
            return [_send(port, link + "/answer", b"{}", {**json_headers, "Content-Length": str(10**10)})]

        def deep_json():
            body = b"[" * 30_000 + b"]" * 30_000  # 60 KB: inside the size limit, far beyond the depth limit
            return [
                _send(port, link + route, body, json_headers) for _ in range(deep) for route in ("/answer", "/preview")
            ]

        def form():
            return [
                _send(
                    port,
                    rlink + "/sessions",
                    b"label=" + b"x" * (1 << 20),
                    {"Content-Type": "application/x-www-form-urlencoded"},
                )
            ]

        wave(f"huge: {parallel} x {huge_mib} MiB chunked", huge)
        wave("declared: Content-Length 10 GB", declared)
        wave(f"deep: {deep} x 2 bodies nested 30,000 levels", deep_json)
        wave("form: 1 MiB researcher form", form)
        out["sent_mib"] = parallel * huge_mib + round(deep * 2 * 60_000 / 2**20, 1) + 1
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", link + "/status")
        out["alive_after"] = conn.getresponse().status == 200
        conn.close()
    finally:
        proc.terminate()
        proc.wait(15)
        if tmp is not None:
            tmp.cleanup()
    return out


def summary_text(r: dict) -> str:
    lines = [
        f"server baseline peak RSS {r['baseline_mib']} MiB; {r['sent_mib']} MiB of bad bodies sent; "
        f"server answering afterwards: {r['alive_after']}"
    ]
    lines += [
        f"{w['wave']:<45} -> {', '.join(w['statuses']):<12} peak RSS growth {w['peak_growth_mib']:6.1f} MiB "
        f"({w['seconds']} s)"
        for w in r["waves"]
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--huge-mib", type=int, default=400)
    parser.add_argument("--parallel", type=int, default=4)
    parser.add_argument("--deep", type=int, default=200)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    result = measure_memory(huge_mib=args.huge_mib, parallel=args.parallel, deep=args.deep)
    text = summary_text(result)
    print(text)
    if args.out:
        Path(args.out).write_text(
            f"$ python benchmarks/bench_study_memory.py {' '.join(argv or sys.argv[1:])}\n"
            f"{text}\n\n{json.dumps(result, indent=1)}\n",
            encoding="utf-8",
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
