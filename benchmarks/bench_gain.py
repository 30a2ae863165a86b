"""Query-generation time and peak memory per interaction type, against a dense reference.

For N in {250, 500, 1000, 2000, 4000} and M = 100 (d = 8, beta = 20) this
prints, measured side by side in this one run:

- the fast path (``inquire_opt.information_gain``: blocked kernels, reused
  buffers, the preference tensor's symmetry) -- time and peak memory;
- the dense reference: the same formulas on full (Q, C, M) arrays, as the
  original implementation builds its N x N x M tensors (the library's
  ``log_probabilities`` + ``gain_from_log_probabilities``), where its estimated
  memory fits under ``--dense-limit`` GB; and the ratio of the two;
- the measured throughput of ``numpy.exp`` on this machine (a reused buffer)
  and the floor it implies: ``TRANSCENDENTALS`` exp-equivalents per tensor
  entry (N^2 M entries for corrections, N(N-1)/2 M for preferences), and the
  fast path's ratio to that floor.

Peak memory is measured with ``tracemalloc`` (NumPy reports its allocations
to it) beyond what the inputs already hold, plus the reused block buffers.

    python benchmarks/bench_gain.py [--sizes 250 500 1000 2000 4000] [--dense-limit 12]
"""

from __future__ import annotations

import argparse
import os
import time
import tracemalloc

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import inquire_opt as io  # noqa: E402
from inquire_opt.acquisition import gains  # noqa: E402
from inquire_opt.acquisition.information_gain import GainWorkspace, gain_from_log_probabilities  # noqa: E402
from inquire_opt.core.types import unit_rows  # noqa: E402

TRANSCENDENTALS = 2  # the kernels need a log (and an exp or a division) per entry
KINDS = ("demonstration", "preference", "correction", "binary")


def exp_seconds_per_element(size: int = 4_000_000, repeats: int = 5) -> float:
    rng = np.random.default_rng(0)
    x = rng.standard_normal(size)
    out = np.empty_like(x)
    np.exp(x, out=out)  # touch the buffer once
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.exp(x, out=out)
        best = min(best, time.perf_counter() - t0)
    return best / size


def entries(kind: str, n: int, m: int) -> int:
    return {"demonstration": n * m, "binary": n * m, "preference": n * (n - 1) // 2 * m, "correction": n * n * m}[kind]


def dense_bytes(kind: str, n: int, m: int) -> int:
    """Rough peak of the dense reference: ~4 full float64 tensors of its choice space."""
    return 4 * 8 * {"demonstration": n * m, "binary": 2 * n * m, "preference": n * (n - 1) * m, "correction": n * n * m}[kind]


def measure(fn):
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    elapsed = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return out, elapsed, peak


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000, 4000])
    parser.add_argument("--weights", "-M", type=int, default=100)
    parser.add_argument("--dense-limit", type=float, default=12.0, help="GB; larger dense runs are skipped")
    args = parser.parse_args(argv)
    m = args.weights
    t_exp = exp_seconds_per_element()
    print(f"numpy.exp throughput: {1e-9 / t_exp:.2f} G elements/s ({t_exp * 1e9:.2f} ns/element); "
          f"floor = {TRANSCENDENTALS} exp-equivalents per tensor entry")
    print(f"{'type':<14}{'N':>6}{'entries':>12}{'fast s':>9}{'fast MB':>9}{'dense s':>9}{'dense MB':>10}"
          f"{'dense/fast':>11}{'floor s':>9}{'fast/floor':>11}{'max rel err':>13}")
    rng = np.random.default_rng(0)
    workspace = GainWorkspace()
    for n in args.sizes:
        phi = unit_rows(rng.standard_normal((n, 8)))
        omega = unit_rows(rng.standard_normal((m, 8)))
        r = io.reward_matrix(phi, omega, 20.0)
        for kind in KINDS:
            interaction = io.get_interaction(kind)
            gains(interaction, r, workspace)  # warm the reused buffers, as every query after the first finds them
            fast, t_fast, peak_fast = measure(lambda: gains(interaction, r, workspace))
            peak_fast += workspace.nbytes  # the reused buffers are part of query generation's memory
            floor = entries(kind, n, m) * TRANSCENDENTALS * t_exp
            if dense_bytes(kind, n, m) <= args.dense_limit * 1e9:
                dense, t_dense, peak_dense = measure(lambda: gain_from_log_probabilities(interaction.log_probabilities(r)))
                err = float(np.max(np.abs(fast - dense) / np.maximum(np.abs(dense), 1e-300)))
                dense_cells = f"{t_dense:9.3f}{peak_dense / 2**20:10.0f}{t_dense / t_fast:11.1f}"
                del dense
            else:
                err = float("nan")
                dense_cells = f"{'skip':>9}{f'~{dense_bytes(kind, n, m) / 1e9:.0f}GB':>10}{'':>11}"
            print(f"{kind:<14}{n:>6}{entries(kind, n, m):>12.2e}{t_fast:9.3f}{peak_fast / 2**20:9.0f}"
                  f"{dense_cells}{floor:9.3f}{t_fast / floor:11.2f}{err:13.1e}", flush=True)


if __name__ == "__main__":
    main()
