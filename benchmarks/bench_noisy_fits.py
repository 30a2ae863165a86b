"""Weight fits on conflicting feedback from a noisy teacher: time and angle to IPOPT's optimum.

An earlier issue claimed that the default gradient ascent takes ~11 s per fit on
inconsistent feedback and ends 25 deg from IPOPT.  This measures it afresh, side by side
in one run: K = 20 answers of a noisy teacher (inquire_opt/teachers/noisy.py) on parameter
estimation (d = 8, N = 200, learner beta = 20), preferences, corrections and binary answers
in turn, under two noise models -- the error-rate teacher (every type errs with
probability 0.3) and a Boltzmann teacher at beta = 2 -- for 6 random problems each.
Every solver fits from the same 4 starts (as the belief's estimate does) with its default
options; times are medians over ``--repeats`` after a warm-up call (compiled problems are
cached per shape, as in a learning run); a fit slower than 2 s is timed once.  The angle is between a solver's best fit and
IPOPT's; the log-likelihood gap is to the best of the three (Clarabel solves the convex
ball relaxation and says ``optimal_inaccurate`` when its optimum lies inside the ball).

    python benchmarks/bench_noisy_fits.py [--problems 6] [--repeats 3]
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
from inquire_opt.teachers.noisy import NoisyTeacher  # noqa: E402

NOISE = {"error 0.3": {"model": "error", "epsilon": 0.3}, "boltzmann 2": {"beta": 2.0}}
TYPES = ("preference", "correction", "binary")
#: seconds above which a fit is timed once (its warm-up call)
SLOW = 2.0


def noisy_feedback(noise: dict, seed: int, k: int, n: int):
    rng = np.random.default_rng(seed)
    domain = io.make_domain("parameter-estimation")
    w_star = domain.random_weights(rng)
    teacher = NoisyTeacher(domain, w_star, n_trajectories=n, **noise)
    items = []
    for i in range(k):
        kind = io.get_interaction(TYPES[i % len(TYPES)])
        samples = domain.sample_trajectories(None, n, rng)
        q = kind.make_query(int(rng.integers(kind.num_queries(n))), samples)
        items.append(kind.make_feedback(q, teacher.answer(q, rng), lambda: domain.sample_trajectories(None, n, rng)))
    errors = sum(teacher.stats[f"noise_{t}"] for t in TYPES)
    return io.FeedbackSet.from_feedback(items, 20.0), unit_rows(rng.standard_normal((4, domain.dim))), errors


def angle(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("-K", type=int, default=20)
    parser.add_argument("-N", type=int, default=200)
    args = parser.parse_args()
    warnings.simplefilter("ignore", SolverWarning)  # statuses are in the table
    names = [s for s in ("gradient-ascent", "ipopt", "clarabel") if SOLVERS.get(s).available()]
    print(
        f"solvers: {names}; K={args.K}, N={args.N}, {args.problems} problems per noise model, "
        f"median of {args.repeats} timed fits after a warm-up, 4 starts each"
    )
    for label, noise in NOISE.items():
        rows = {name: [] for name in names}
        wrong = []
        for p in range(args.problems):
            fs, starts, errors = noisy_feedback(noise, 1000 + p, args.K, args.N)
            wrong.append(errors)
            fits = {}
            for name in names:
                solver = io.make_solver(name)
                t0 = time.perf_counter()
                result = solver.fit(fs, starts)  # warm-up (builds and caches compiled problems)
                times = [time.perf_counter() - t0]
                if times[0] < SLOW:  # a call over SLOW seconds is timed once: the warm-up is its time
                    times = []
                    for _ in range(args.repeats):
                        t0 = time.perf_counter()
                        result = solver.fit(fs, starts)
                        times.append(time.perf_counter() - t0)
                fits[name] = (result, statistics.median(times))
            best_ll = max(float(fs.log_likelihood(r.best[None] / np.linalg.norm(r.best))[0]) for r, _ in fits.values())
            for name, (r, t) in fits.items():
                w = r.best / np.linalg.norm(r.best)
                rows[name].append(
                    (
                        t,
                        angle(w, fits["ipopt"][0].best) if "ipopt" in fits else float("nan"),
                        best_ll - float(fs.log_likelihood(w[None])[0]),
                        r.status.value,
                        int(np.max(r.iterations)),
                    )
                )
        print(f"\n{label}: answers differing from the oracle's per problem: mean {np.mean(wrong):.1f} of {args.K}")
        print(
            f"{'solver':<17}{'ms/fit median':>14}{'ms/fit max':>11}{'deg to ipopt mean':>19}{'max':>7}"
            f"{'ll gap (sphere) mean':>22}{'iterations max':>16}  statuses"
        )
        for name in names:
            t, a, gap, status, it = zip(*rows[name])
            print(
                f"{name:<17}{1e3 * np.median(t):14.1f}{1e3 * np.max(t):11.1f}{np.mean(a):19.3f}{np.max(a):7.2f}"
                f"{np.mean(gap):22.2e}{max(it):16d}  {', '.join(sorted(set(status)))}"
            )


if __name__ == "__main__":
    main()
