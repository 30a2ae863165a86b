"""Does choosing the query state pick states that are really more informative, or states whose
gain only looks large on the belief's M samples (a winner's curse)?

The state-choosing INQUIRE (``inquire_opt/learning/states.py``) takes the maximum over S
candidate states of each state's best gain (Eq. 9), every gain estimated from the same M belief
samples Omega_A.  The maximum of S noisy estimates is biased upward, and more so as S grows.
This probe re-scores every choice on an independent belief Omega_B: the belief sampler's own
update run again on the same feedback from another seed (the paper's sampler re-draws its M
starts at every update, so A and B are two independent draws of the same belief; before any
feedback, two uniform draws).

Per domain and run, plain INQUIRE learns from its run's query states, as in the campaign (the
campaign's seeds: the same ground truth, query states, sample sets and candidate states). At
the checkpoint queries it is also offered the run's S = 16 candidates (the first is the run's
own state). For every candidate j, it takes the best (type, query) under A and scores that same
query under B; then, for S in {1, 4, 16}, the choice j* = argmax over the first S candidates of
the A-gain. Printed, as means over runs and checkpoints:

- ``A``: the chosen query's gain on Omega_A (what the agent believes it gets);
- ``B``: the same query's gain on Omega_B (an unbiased estimate of what it gets);
- ``A - B``: the optimism of the choice;
- ``B-best``: the best B-gain among the S candidates' A-chosen queries (what a chooser that
  knew the true gains would get, up to B's own noise);
- ``demo``: the share of choices that ask for a demonstration;
- ``closer``: how much nearer to w* the belief's mean gets when the oracle answers the chosen
  query and the agent updates on it (on a copy: the agent goes on from the run's own state),
  with the same answer and update draws for every S, so the S are compared paired.

If state selection works, ``B`` grows with S; a winner's curse shows as ``A - B`` growing
with S while ``B`` does not. If ``B`` grows but ``closer`` does not, the choice finds more
information gain, but gain that does not bring the estimate nearer to w*.

    python benchmarks/state_choice_probe.py [--domains pizza,lds] [--runs 3] [--checkpoints 0,2,5,10]
                                            [--belief metropolis] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import inquire_opt as io  # noqa: E402
from inquire_opt.acquisition.information_gain import reward_matrix  # noqa: E402
from inquire_opt.core.likelihood import FeedbackSet  # noqa: E402
from inquire_opt.core.metrics import distance  # noqa: E402
from inquire_opt.core.types import Belief  # noqa: E402
from inquire_opt.learning.agents import SampleSizes, TeacherModel, make_agent  # noqa: E402
from inquire_opt.running.experiment import candidate_states, prepare_run, prepare_task, query_states  # noqa: E402
from inquire_opt.running.seeds import rng_for  # noqa: E402

SIZES = (1, 4, 16)


def _gains(agent, phi: np.ndarray, omega: np.ndarray, rng) -> dict[str, np.ndarray]:
    """Every type's gain vector over its queries, from belief samples ``omega`` (Algorithm 2's), all in
    float64 (the gain under B of the query best under A is not a maximum, so it must be exact)."""
    r = reward_matrix(phi, omega, agent.beta)
    return {
        t.name: np.asarray(
            agent.acquisition(t, agent.betas.rewards(t.name, r), workspace=agent.exact_workspace, rng=rng), dtype=float
        ).copy()
        for t in agent.candidate_types()
    }


def _probe_state(agent, samples, omega_a, omega_b, rng):
    """The best (type, query) of one state under A: its A-gain, its B-gain, its type, the query."""
    a, b = _gains(agent, samples.phi, omega_a, rng), _gains(agent, samples.phi, omega_b, rng)
    name = max(a, key=lambda t: a[t].max())  # ties: the first type, as select() does
    k = int(np.argmax(a[name]))
    kind = next(t for t in agent.candidate_types() if t.name == name)
    return float(a[name][k]), float(b[name][k]), name, kind.make_query(k, samples)


def _distance_after(agent, query, teacher, w_star, rng) -> float:
    """The distance to w* of the belief's mean after the teacher answers ``query`` (the agent's
    own update on a copy of its feedback; the agent itself is left as it was)."""
    answer = teacher.answer(query, rng)
    feedback = query.kind.make_feedback(
        query, answer, lambda: agent.domain.sample_trajectories(query.state, agent.n_trajectories, rng)
    )
    packed = agent._packed.extend(FeedbackSet.from_feedback([feedback], agent.beta))
    return distance(agent.belief_sampler.update(packed, agent.belief, rng).mean, w_star)


def probe(
    domain_name: str, runs: int, checkpoints: list[int], n: int, m: int, k_max: int, seed: int, belief: str = "restarts"
) -> dict:
    config = io.ExperimentConfig(
        domain=domain_name,
        agents=("inquire",),
        n_trajectories=n,
        n_weights=m,
        n_queries=k_max,
        runs=runs,
        seed=seed,
        belief=belief,
    ).resolve()
    domain = config.make_domain()
    task = prepare_task(config, 0, domain)
    rows = {s: [] for s in SIZES}
    for run in range(runs):
        states = query_states(config, domain, 0, run)
        sets = prepare_run(config, 0, run, domain)
        extra = candidate_states(config, domain, 0, run, max(SIZES))
        agent = make_agent(
            "inquire",
            domain,
            sizes=SampleSizes(n_trajectories=n, n_weights=m),
            teacher_model=TeacherModel(beta=config.beta),
            belief_sampler=config.make_belief_sampler(),
        )
        agent_rng = np.random.default_rng((seed, run, 1))
        agent.reset(agent_rng, initial=Belief.uniform(domain.dim, m, rng_for(seed, 5, 0, run)))
        teacher = config.make_teacher(domain, task.w_star)
        teacher_rng = np.random.default_rng((seed, run, 2))
        probe_teacher = config.make_teacher(domain, task.w_star)  # answers the probe's questions
        for k in range(max(checkpoints) + 1):
            if k in checkpoints:
                probe_rng = np.random.default_rng((seed, run, k, 3))
                if agent.feedback:
                    omega_b = agent.belief_sampler.update(agent._packed, agent.belief, probe_rng).omega
                else:
                    omega_b = Belief.uniform(domain.dim, m, probe_rng).omega
                offered = [sets[k]] + [
                    domain.sample_trajectories(s, n, rng_for(seed, 8, 0, run, k, j))
                    for j, s in enumerate(extra[k], start=1)
                ]
                scored = [_probe_state(agent, s, agent.belief.omega, omega_b, probe_rng) for s in offered]
                now = distance(agent.belief.mean, task.w_star)
                for size in SIZES:
                    first = scored[:size]
                    j = int(np.argmax([a for a, *_ in first]))  # ties: the earlier candidate
                    # the same answer and update draws for every S: a paired comparison
                    after = _distance_after(
                        agent, first[j][3], probe_teacher, task.w_star, np.random.default_rng((seed, run, k, 4))
                    )
                    rows[size].append(
                        (
                            first[j][0],
                            first[j][1],
                            max(b for _, b, *_ in first),
                            first[j][2] == "demonstration",
                            now - after,
                        )
                    )
            selection = agent.select(states[k], agent_rng, samples=sets[k])
            agent.learn(selection.query, teacher.answer(selection.query, teacher_rng), agent_rng)
    return {s: np.array(v, dtype=float) for s, v in rows.items()}


def _mean_se(x: np.ndarray, digits: int = 3) -> str:
    se = x.std(ddof=1) / np.sqrt(len(x)) if len(x) > 1 else float("nan")
    return f"{x.mean():+.{digits}f} +- {se:.{digits}f}"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domains", default="pizza,lds")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--checkpoints", default="0,2,5,10", help="queries at which every S is probed")
    p.add_argument("-N", type=int, default=1000)
    p.add_argument("-M", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--belief", default="restarts", help="the belief sampler (default: the paper's restarts)")
    p.add_argument("--quick", action="store_true", help="N = 100, M = 20, 2 runs, checkpoints 0, 2")
    args = p.parse_args(argv)
    n, m, runs, checkpoints = args.N, args.M, args.runs, [int(c) for c in args.checkpoints.split(",")]
    if args.quick:
        n, m, runs, checkpoints = 100, 20, 2, [0, 2]
    print(
        f"N = {n}, M = {m}, {runs} runs, checkpoints {checkpoints}, belief {args.belief}; gains in nats, "
        "means over runs and checkpoints"
    )
    print(
        f"{'domain':8s} {'S':>3s} {'A':>7s} {'B':>7s} {'A - B':>7s} {'B-best':>7s} {'demo':>5s} {'closer':>8s}"
        "   (B minus S = 1's B +- SE; closer minus S = 1's +- SE)"
    )
    for name in args.domains.split(","):
        t0 = time.perf_counter()
        rows = probe(name, runs, checkpoints, n, m, max(checkpoints) + 1, args.seed, args.belief)
        base = rows[1][:, 1]
        for size in SIZES:
            a, b, best, demo, drop = rows[size].T
            diff, gained = b - base, drop - rows[1][:, 4]
            print(
                f"{name:8s} {size:3d} {a.mean():7.3f} {b.mean():7.3f} {(a - b).mean():7.3f} {best.mean():7.3f} "
                f"{demo.mean():5.2f} {drop.mean():8.4f}   ({_mean_se(diff)}; {_mean_se(gained, 4)})"
            )
        print(f"{'':8s} ({len(base)} choices per S, {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
