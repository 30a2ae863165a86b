"""Time per weight fit and per belief update, for every solver and sampler, side by side.

Feedback: K = 20 oracle answers on parameter estimation (d = 8, beta = 20) of
three kinds -- 20 preferences, 20 corrections, and a mix of 7 preferences, 7
corrections and 6 binary answers (each binary item holds 1000 fresh samples).
Each fit starts from 4 points (as the belief's estimate does); each belief
update draws M = 100 samples.  Clarabel on negative binary feedback runs the
convex-concave procedure, one conic solve per step and start; its belief
update costs what its fit costs and is not timed again.  Times are medians over repeats (a call over 2 s
is timed once), measured in this one run; ratios are to gradient ascent on the
same feedback.

    python benchmarks/bench_solvers.py [--repeats 5] [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import inquire_opt as io  # noqa: E402
from inquire_opt.core.types import unit_rows  # noqa: E402
from inquire_opt.learning.weight_solvers import SOLVERS, SolverWarning  # noqa: E402


def feedback(kind: str, k: int, n: int, rng: np.random.Generator) -> io.FeedbackSet:
    domain = io.make_domain("parameter-estimation")
    teacher = io.OracleTeacher(domain, domain.random_weights(rng), n_trajectories=n)
    plan = {"preferences": ["preference"] * k, "corrections": ["correction"] * k}.get(
        kind, (["preference", "correction", "binary"] * k)[:k]
    )
    items = []
    for name in plan:
        samples = domain.sample_trajectories(None, n, rng)
        t = io.get_interaction(name)
        q = t.make_query(int(rng.integers(t.num_queries(n))), samples)
        items.append(t.make_feedback(q, teacher.answer(q, rng), lambda: domain.sample_trajectories(None, n, rng)))
    return io.FeedbackSet.from_feedback(items, 20.0)


def median_time(fn, repeats: int, slow: float = 2.0) -> float:
    """Median over ``repeats`` after a warm-up call (which builds and caches compiled
    problems, as a learning run does after its first query); a call slower than
    ``slow`` seconds is measured once, on the warm-up call itself."""
    t0 = time.perf_counter()
    out = fn()
    first = time.perf_counter() - t0
    if first > slow:
        return first, out
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="N = 200 samples per binary item, 2 repeats")
    args = parser.parse_args(argv)
    n = 200 if args.quick else 1000
    repeats = 2 if args.quick else args.repeats
    rng = np.random.default_rng(0)
    solvers = [s for s in SOLVERS if SOLVERS.get(s).available()]
    kinds = ["preferences", "corrections", "mixed+binary"]
    sets = {kind: feedback(kind, 20, n, rng) for kind in kinds}
    starts = unit_rows(rng.standard_normal((4, 8)))
    prior = io.Belief.uniform(8, 100, rng)
    warnings.simplefilter("ignore", SolverWarning)  # inaccurate statuses are reported in the table

    print(f"weight fit from 4 starts, K = 20, d = 8, beta = 20 (median of {repeats}; ratio to gradient-ascent)")
    print(f"{'feedback':<14}" + "".join(f"{s:>30}" for s in solvers))
    for kind in kinds:
        base = None
        cells = []
        set_valued = bool(np.any(sets[kind].plus_sizes > 1))
        for name in solvers:
            options = {"tol": 1e-8} if name == "gradient-ascent" else {}
            solver = io.make_solver(name, **options)
            t, result = median_time(lambda: solver.fit(sets[kind], starts), repeats)
            status = result.status.value.replace("optimal_inaccurate", "inaccurate").replace(
                "max_iterations", "max_iter"
            )
            base = t if base is None else base
            cells.append(f"{t * 1e3:9.1f} ms x{t / base:7.2f} {status[:10]:>10}")
        print(f"{kind:<14}" + "".join(f"{c:>30}" for c in cells))

    print()
    print(f"belief update, M = 100 samples (median of {repeats}; ratio to restarts + gradient-ascent)")
    header = [f"{b}+{s}" for b in ("restarts", "metropolis") for s in solvers]
    print(f"{'feedback':<14}" + "".join(f"{h:>28}" for h in header))
    for kind in kinds:
        base = None
        cells = []
        set_valued = bool(np.any(sets[kind].plus_sizes > 1))
        for belief in ("restarts", "metropolis"):
            for name in solvers:
                if name == "clarabel" and set_valued:
                    cells.append(f"{'(CCP: as the fit above)':>28}")
                    continue
                sampler = io.make_belief_sampler(belief, estimate_solver=name)
                t, _ = median_time(lambda: sampler.update(sets[kind], prior, rng), repeats)
                base = t if base is None else base
                cells.append(f"{t * 1e3:10.1f} ms x{t / base:7.2f}")
        print(f"{kind:<14}" + "".join(f"{c:>28}" for c in cells))


if __name__ == "__main__":
    main()
