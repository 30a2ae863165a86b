"""Each domain's trajectory optimiser against best-of-1000 random trajectories, side by side.

For every registered domain with a state, on the same states and weights
(the domain's ground truth ``w*`` and random unit weights), it prints the
reward of the optimiser's trajectory and of the best of N = 1000 uniformly
sampled trajectories (the reference implementation's "optimal" trajectory),
the same for the least optimal / worst, and the time each took (the first
call at a state, and again at the same state with new weights: Lunar
Lander's first call builds its per-state pool); plus the time of one sample
of N = 1000 and of one correction answered by the oracle.
Times are medians over the cases, measured in this one run, on one thread.

    python benchmarks/bench_domains.py [--cases 4] [--quick]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from inquire_opt.core.domain import make_domain  # noqa: E402
from inquire_opt.core.interactions import get_interaction  # noqa: E402
from inquire_opt.core.types import unit_rows  # noqa: E402
from inquire_opt.teachers.oracle import OracleTeacher  # noqa: E402


def timed(f, *args):
    t0 = time.perf_counter()
    out = f(*args)
    return out, time.perf_counter() - t0


def bench(name: str, cases: int, n: int, rng: np.random.Generator) -> dict:
    d = make_domain(name)
    w_star = d.random_weights(rng)
    rows = []
    warm = d.random_state(rng)
    d.optimal_trajectory(warm, w_star, rng)  # builds solvers, imports the simulator
    for k in range(cases):
        state = d.random_state(rng)
        w = w_star if k % 2 == 0 else unit_rows(rng.standard_normal((1, d.dim)))[0]
        samples, t_sample = timed(d.sample_trajectories, state, n, rng)
        r = samples.phi @ w
        best, t_opt = timed(d.optimal_trajectory, state, w, rng)
        worst, t_least = timed(d.least_optimal_trajectory, state, w, rng)
        w2 = unit_rows((w + 0.3 * rng.standard_normal(d.dim))[None])[0]
        _, t_again = timed(d.optimal_trajectory, state, w2, rng)  # the same state, new weights
        corr = get_interaction("correction").make_query(int(np.argsort(r)[n // 2]), samples)
        teacher = OracleTeacher(d, w, n_trajectories=n, max_rejection_rounds=d.rejection_rounds)
        _, t_corr = timed(teacher.answer, corr, rng)
        rows.append(
            dict(
                opt=best.reward(w),
                rand=float(r.max()),
                least=worst.reward(w),
                rmin=float(r.min()),
                t_opt=t_opt,
                t_again=t_again,
                t_least=t_least,
                t_sample=t_sample,
                t_corr=t_corr,
            )
        )
    return {"name": name, "rows": rows, "stats": dict(getattr(d, "stats", {}))}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=4, help="states (and weights) per domain")
    parser.add_argument("--quick", action="store_true", help="2 cases, N = 200 (a smoke run)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    cases, n = (2, 200) if args.quick else (args.cases, 1000)
    rng = np.random.default_rng(args.seed)
    results = [bench(name, cases, n, rng) for name in ("lds", "lander", "pizza")]
    print(f"trajectory optimiser vs best-of-{n} random (rewards phi.w; weights alternate w* and random)")
    print(
        "| domain | case | optimiser | best of N | gain | least-optimal | worst of N | "
        "t optimiser (s) | t again, new w (s) | t least (s) | t sample N (s) | t correction (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for res in results:
        for k, r in enumerate(res["rows"]):
            print(
                f"| {res['name']} | {k} | {r['opt']:.4f} | {r['rand']:.4f} | {r['opt'] - r['rand']:+.4f} | "
                f"{r['least']:.4f} | {r['rmin']:.4f} | {r['t_opt']:.3f} | {r['t_again']:.3f} | {r['t_least']:.3f} | "
                f"{r['t_sample']:.3f} | {r['t_corr']:.3f} |"
            )
    print()
    print(
        "| domain | median t optimiser (s) | median t again (s) | median t sample N (s) | optimiser >= best of N | least <= worst of N | stats |"
    )
    print("|---|---|---|---|---|---|---|")
    for res in results:
        rows = res["rows"]
        print(
            f"| {res['name']} | {statistics.median(r['t_opt'] for r in rows):.3f} | "
            f"{statistics.median(r['t_again'] for r in rows):.3f} | "
            f"{statistics.median(r['t_sample'] for r in rows):.3f} | "
            f"{sum(r['opt'] >= r['rand'] - 1e-12 for r in rows)}/{len(rows)} | "
            f"{sum(r['least'] <= r['rmin'] + 1e-12 for r in rows)}/{len(rows)} | {res['stats']} |"
        )


if __name__ == "__main__":
    main()
