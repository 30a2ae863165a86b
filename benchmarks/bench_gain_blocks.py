"""The selection's gain kernels at several block sizes, alone and with the campaign's workers.

The preference and correction kernels (``inquire_opt.acquisition.information_gain``)
work through the N^2 M tensor in blocks of query rows held in reused buffers of
``GainWorkspace(block_bytes)``; each block is swept about seven times (an add, a log,
a division, sums and contractions), so the time depends on where the buffers live.
This prints, for each block size, the seconds of one INQUIRE selection's two big
kernels (preference + correction at N = 1000, M = 100, d = 8, beta = 20):

- with ``--processes`` processes (default 1 and 2) running the same kernels at the same
  time, as a campaign's workers do on this machine's cores (they share the caches
  beyond L2 and the memory bus);
- the ratio to the largest block size in the list (``--blocks``, the first is the reference);
- whether the gains equal the reference block size's bit for bit (the correction kernel's
  rows do not depend on the block; the preference kernel's batched matmul may round
  differently when the block's column count changes), and the largest difference.

    python benchmarks/bench_gain_blocks.py [--blocks 4 2 1 0.5] [--processes 1 2] [--repeats 3] [--rounds 5]

The machine's speed drifts by tens of percent over seconds (a shared host), so the block
sizes are measured in interleaved rounds and the medians compared.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from inquire_opt.acquisition.information_gain import GainWorkspace, correction_gains, preference_gains  # noqa: E402
from inquire_opt.core.response import reward_matrix  # noqa: E402
from inquire_opt.core.types import unit_rows  # noqa: E402


def rewards(n: int, m: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return reward_matrix(unit_rows(rng.standard_normal((n, 8))), unit_rows(rng.standard_normal((m, 8))), 20.0)


def _worker(block_bytes: int, n: int, m: int, repeats: int, barrier, out) -> None:
    r = rewards(n, m)
    ws = GainWorkspace(block_bytes)
    preference_gains(r, ws), correction_gains(r, ws)  # the buffers exist, as from the second query on
    barrier.wait()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        preference_gains(r, ws)
        correction_gains(r, ws)
        times.append(time.perf_counter() - t0)
    out.put(statistics.median(times))


def concurrent_seconds(block_bytes: int, processes: int, n: int, m: int, repeats: int) -> float:
    """Median seconds per selection, averaged over ``processes`` processes started together."""
    ctx = mp.get_context("fork")
    barrier, out = ctx.Barrier(processes), ctx.Queue()
    procs = [ctx.Process(target=_worker, args=(block_bytes, n, m, repeats, barrier, out)) for _ in range(processes)]
    for p in procs:
        p.start()
    results = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return float(np.mean(results))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--blocks", type=float, nargs="+", default=[4.0, 2.0, 1.0, 0.5], help="MB; the first is the reference"
    )
    parser.add_argument("--processes", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeats", type=int, default=3, help="selections per process and measurement")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds over the block sizes")
    parser.add_argument("-N", type=int, default=1000)
    parser.add_argument("-M", type=int, default=100)
    args = parser.parse_args(argv)
    if any(b <= 0 for b in args.blocks) or any(p < 1 for p in args.processes) or min(args.repeats, args.rounds) < 1:
        parser.error("block sizes must be > 0 MB, processes, repeats and rounds >= 1")
    n, m = args.N, args.M
    r = rewards(n, m)
    blocks = [int(b * 2**20) for b in args.blocks]
    # every block size is measured once per round, so a slow spell of the machine hits them all
    seconds = {(p, b): [] for p in args.processes for b in blocks}
    for _ in range(args.rounds):
        for p in args.processes:
            for b in blocks:
                seconds[p, b].append(concurrent_seconds(b, p, n, m, args.repeats))
    print(
        f"preference + correction gains, N = {n}, M = {m}: seconds per selection, median over {args.rounds} "
        f"interleaved rounds of {args.repeats}"
    )
    header = "".join(f"{f'{p} proc s':>11}{'ratio':>7}" for p in args.processes)
    print(f"{'block MB':>9}{header}{'corr equal':>12}{'pref equal':>12}{'pref max diff':>15}")
    ws = GainWorkspace(blocks[0])
    reference = (preference_gains(r, ws), correction_gains(r, ws))
    for b in blocks:
        ws = GainWorkspace(b)
        gains = (preference_gains(r, ws), correction_gains(r, ws))
        cells = ""
        for p in args.processes:
            mid, ref = statistics.median(seconds[p, b]), statistics.median(seconds[p, blocks[0]])
            cells += f"{mid:11.3f}{mid / ref:7.2f}"
        pref_equal = bool(np.array_equal(gains[0], reference[0]))
        corr_equal = bool(np.array_equal(gains[1], reference[1]))
        diff = float(np.max(np.abs(gains[0] - reference[0])))
        print(f"{b / 2**20:9.2f}{cells}{str(corr_equal):>12}{str(pref_equal):>12}{diff:15.1e}", flush=True)


if __name__ == "__main__":
    main()
