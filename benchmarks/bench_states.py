"""What choosing the query state costs: seconds per query for S candidate states, side by side.

For each domain (the linear system, Lunar Lander, pizza) at the paper's N = 1000, M = 100,
an INQUIRE belief that has seen a demonstration and a few preferences, and S in {1, 4, 16}
candidate states, it times in one run, interleaved over several queries:

- ``select``: the state-choosing agent's selection among the S candidates (S reward
  matrices and every type's gain, in the agent's reused kernel workspace), against INQUIRE's
  selection from one state (S = 1 is exactly that);
- ``sample``: drawing the S - 1 extra candidates' sample sets (N trajectories each), which
  a campaign shares between the agents of a run offered the same states.

It prints seconds per query and the ratio to S = 1; the selection's ratio has S itself as its
floor-free reference (S independent selections cost S times one).

    python benchmarks/bench_states.py [--domains lds,lander,pizza] [--states 1,4,16] [--queries 3] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import inquire_opt as io  # noqa: E402
from inquire_opt.learning.agents import SampleSizes, make_agent  # noqa: E402


def _trained(domain, n: int, m: int, states: int, rng):
    """A state-choosing agent whose belief has seen a demonstration and three preferences."""
    agent = make_agent("inquire-s4", domain, sizes=SampleSizes(n_trajectories=n, n_weights=m), states=states)
    agent.reset(np.random.default_rng(0))
    teacher = io.OracleTeacher(domain, domain.random_weights(rng))
    for _ in range(4):
        s = domain.random_state(rng)
        selection = agent.select(s, rng, samples=domain.sample_trajectories(s, n, rng))
        agent.learn(selection.query, teacher.answer(selection.query, rng), rng)
    return agent


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domains", default="lds,lander,pizza")
    p.add_argument("--states", default="1,4,16")
    p.add_argument("--queries", type=int, default=3, help="queries timed per domain and S")
    p.add_argument("-N", type=int, default=1000)
    p.add_argument("-M", type=int, default=100)
    p.add_argument("--quick", action="store_true", help="N = 200, M = 30, S in {1, 4}, 1 query")
    args = p.parse_args(argv)
    sizes = [int(s) for s in args.states.split(",")]
    n, m, queries = args.N, args.M, args.queries
    if args.quick:
        n, m, queries, sizes = 200, 30, 1, [1, 4]
    print(f"choosing the query state: seconds per query at N = {n}, M = {m} ({queries} queries per cell)")
    print(f"{'domain':<8}{'S':>4}{'select s':>11}{'x S=1':>8}{'sample s':>11}{'total s':>10}{'x S=1':>8}")
    for name in args.domains.split(","):
        domain = io.ExperimentConfig(domain=name).resolve().make_domain()
        rng = np.random.default_rng(1)
        agents = {s: _trained(domain, n, m, s, np.random.default_rng(1)) for s in sizes}
        select = {s: 0.0 for s in sizes}
        sets, sampling = 0, 0.0  # the extra candidates' sets: the time of one, times S - 1
        for _ in range(queries):
            states = [domain.random_state(rng) for _ in range(max(sizes))]
            first = domain.sample_trajectories(states[0], n, rng)
            t0 = time.perf_counter()
            extra = [domain.sample_trajectories(s, n, rng) for s in states[1:]]
            sampling, sets = sampling + time.perf_counter() - t0, sets + len(extra)
            for s in sizes:  # interleaved: every S on the same query's candidates
                offered = [(states[0], first)] + list(zip(states[1:s], extra[: s - 1]))
                t0 = time.perf_counter()
                agents[s].select_state(offered, np.random.default_rng(2))
                select[s] += time.perf_counter() - t0
        per_set = sampling / max(sets, 1)
        sample = {s: per_set * (s - 1) * queries for s in sizes}
        base = (select[sizes[0]] + sample[sizes[0]]) / queries
        for s in sizes:
            total = (select[s] + sample[s]) / queries
            print(
                f"{name:<8}{s:>4}{select[s] / queries:>11.3f}{select[s] / select[sizes[0]]:>8.1f}"
                f"{sample[s] / queries:>11.3f}{total:>10.3f}{total / base:>8.1f}"
            )


if __name__ == "__main__":
    main()
