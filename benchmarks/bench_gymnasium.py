"""Pendulum-v1 rollouts through the gymnasium adapter against a bare ``env.step`` loop, side by side.

The same uniformly random piecewise-constant control sequences (8 segments over the 200
steps, as the adapter's defaults hold them), replayed from one reset seed by:

- ``bare``: ``gym.make("Pendulum-v1")``, ``reset(seed=s)`` and 200 ``env.step`` calls with the
  actions precomputed, nothing kept: the floor of any adapter;
- ``adapter``: ``GymnasiumDomain.rollout_features`` (the replay keeps the observations and
  actions, then calls the example's ``features(observations, actions)``);
- ``replay``: the adapter's replay alone (no feature function): the feature function's share;
- ``sync-8``: ``gymnasium.vector.SyncVectorEnv`` of 8 copies reset with ``seed=[s] * 8`` and
  stepped in lockstep (8 rollouts per pass);
- ``async-2``: ``gymnasium.vector.AsyncVectorEnv`` of 2 worker processes, likewise.

Rounds are interleaved, in a rotating order, so a machine whose speed drifts slows every
method alike; it prints each method's rollouts per second (median over rounds, and the
range), the adapter's ratio to the bare loop per round (median), and the measured cost of
one query's sample set (``sample_trajectories`` at N = 1000) on Pendulum-v1.  ``--cem`` adds the
optimiser at its defaults against the best of 2000 random rollouts on a few (state, w): rewards,
seconds and rollouts of each.  ``--lander`` times the lander through the adapter
(``examples/lander.py``) against the hand-built ``lander`` domain (its fast simulator, and
``simulator="gymnasium"``), interleaved on the same states and controls, and checks their
features agree.

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=. python benchmarks/bench_gymnasium.py [--rounds 6] [--rollouts 100] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from inquire_opt.domains.gymnasium import GymnasiumDomain  # noqa: E402
from inquire_opt.domains.gymnasium_env import segment_index  # noqa: E402

HORIZON, SEGMENTS, STATE = 200, 8, 12345


def _actions(u: np.ndarray) -> np.ndarray:
    """(R, S, 1) controls in [-1, 1] -> (R, H, 1) float32 torques in [-2, 2], held per segment."""
    return (2.0 * u[:, segment_index(HORIZON, SEGMENTS), :]).astype(np.float32)


def bare(env, u: np.ndarray) -> None:
    """The floor: one float32 action array per segment made beforehand, then reset and step."""
    seg = segment_index(HORIZON, SEGMENTS).tolist()
    for row in u:
        per_segment = [np.array([2.0 * v], dtype=np.float32) for v in row[:, 0]]
        env.reset(seed=STATE)
        for t in range(HORIZON):
            env.step(per_segment[seg[t]])


def vector(venv, acts: np.ndarray) -> None:
    n = venv.num_envs
    for i in range(0, len(acts), n):
        block = acts[i : i + n]
        if len(block) < n:  # the last pass: pad with copies, their results unused
            block = np.concatenate([block, np.repeat(block[-1:], n - len(block), axis=0)])
        venv.reset(seed=[STATE] * n)
        for t in range(HORIZON):
            venv.step(block[:, t])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--rollouts", type=int, default=100, help="rollouts per method and round")
    parser.add_argument("--quick", action="store_true", help="2 rounds of 24 rollouts")
    parser.add_argument("--cem", type=int, default=0, metavar="CASES", help="CEM against 2000 random rollouts")
    parser.add_argument("--lander", action="store_true", help="the lander: adapter against the hand-built domain")
    args = parser.parse_args(argv)
    rounds, n = (2, 24) if args.quick else (args.rounds, args.rollouts)
    from examples.pendulum import features

    domain = GymnasiumDomain(env="Pendulum-v1", features=features, horizon=HORIZON, segments=SEGMENTS)
    env = gym.make("Pendulum-v1")
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("Pendulum-v1")] * 8)
    async_ = gym.vector.AsyncVectorEnv([lambda: gym.make("Pendulum-v1")] * 2)
    replay = domain._replayer.run
    methods = {
        "bare": lambda u: bare(env, u),
        "adapter": lambda u: domain.rollout_features(STATE, u),
        "replay": lambda u: [replay(STATE, row) for row in u],
        "sync-8": lambda u: vector(sync, _actions(u)),
        "async-2": lambda u: vector(async_, _actions(u)),
    }
    rng = np.random.default_rng(0)
    rates: dict[str, list[float]] = {m: [] for m in methods}
    ratios = []
    names = list(methods)
    try:
        for r in range(rounds):
            u = rng.uniform(-1, 1, (n, SEGMENTS, 1))
            order = names[r % len(names) :] + names[: r % len(names)]
            took = {}
            for m in order:
                t0 = time.perf_counter()
                methods[m](u)
                took[m] = time.perf_counter() - t0
                rates[m].append(n / took[m])
            ratios.append(took["adapter"] / took["bare"])
        obs, act, _ = replay(STATE, u[0])
        t0 = time.perf_counter()
        for _ in range(1000):
            features(obs, act)
        feature_us = (time.perf_counter() - t0) * 1e3
        t0 = time.perf_counter()
        samples = domain.sample_trajectories(STATE, 1000, np.random.default_rng(1))
        sample_set = time.perf_counter() - t0
    finally:
        sync.close()
        async_.close()
    print(f"Pendulum-v1, {HORIZON} steps in {SEGMENTS} segments, {rounds} interleaved rounds of {n} rollouts")
    print(f"{'method':<10} {'rollouts/s (median)':>20} {'range':>18} {'us/step':>9}")
    for m in names:
        x = np.array(rates[m])
        print(
            f"{m:<10} {np.median(x):>20.0f} {f'{x.min():.0f}-{x.max():.0f}':>18} {1e6 / np.median(x) / HORIZON:>9.1f}"
        )
    share = feature_us * 1e-6 * np.median(rates["adapter"])
    print(
        f"adapter / bare time per round: median {np.median(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f}); "
        f"the feature function: {feature_us:.0f} us a call (1000 calls on one rollout), {100 * share:.1f}% of an "
        "adapter rollout"
    )
    print(
        f"one query's sample set (N = 1000 rollouts, sample_trajectories): {sample_set:.2f} s "
        f"({len(samples)} rollouts, {1000 / sample_set:.0f}/s)"
    )
    if args.cem:
        cem(domain, args.cem)
    if args.lander:
        lander(rounds, n)


def lander(rounds: int, n: int) -> None:
    """Rollouts/s of the lander: the adapter, the hand-built domain's fast simulator and its gymnasium path."""
    from examples.lander import OPTIONS
    from inquire_opt.domains.lander import LunarLanderDomain

    ways = {
        "adapter": GymnasiumDomain(**OPTIONS),
        "hand-built fast": LunarLanderDomain(),
        "hand-built gymnasium": LunarLanderDomain(simulator="gymnasium"),
    }
    rng = np.random.default_rng(4)
    rates: dict[str, list[float]] = {k: [] for k in ways}
    same = True
    names = list(ways)
    for r in range(rounds):
        state, u = int(rng.integers(0, 2**31 - 1)), rng.uniform(-1, 1, (n, 10, 2))
        phis = {}
        for k in names[r % 3 :] + names[: r % 3]:
            t0 = time.perf_counter()
            phis[k] = ways[k].rollout_features(state, u)
            rates[k].append(n / (time.perf_counter() - t0))
        same &= all(np.array_equal(phis["adapter"], phis[k]) for k in names)
    print(f"LunarLanderContinuous-v3, {rounds} interleaved rounds of {n} rollouts (one state each)")
    for k in names:
        print(f"  {k:<22} {np.median(rates[k]):>8.0f} rollouts/s (range {min(rates[k]):.0f}-{max(rates[k]):.0f})")
    print(f"  features identical bit for bit: {same}")


def cem(domain: GymnasiumDomain, cases: int) -> None:
    """The CEM (defaults) against the best and worst of 2000 random rollouts, per (state, w)."""
    rng = np.random.default_rng(2)
    print(f"CEM (pool {domain.pool_size}, {domain.cem_iterations} x {domain.cem_population}) against 2000 random")
    for _ in range(cases):
        state, w = domain.random_state(rng), domain.random_weights(rng)
        t0 = time.perf_counter()
        r = domain.sample_trajectories(state, 2000, rng).phi @ w
        t_random = time.perf_counter() - t0
        before = domain.stats["rollouts"]
        t0 = time.perf_counter()
        best = domain.optimal_trajectory(state, w).reward(w)
        t_best, n_best = time.perf_counter() - t0, domain.stats["rollouts"] - before
        worst = domain.least_optimal_trajectory(state, w).reward(w)
        print(
            f"  state {state}: max {best:.4f} (CEM, {t_best:.1f} s, {n_best} rollouts incl. the pool) vs "
            f"{r.max():.4f} (random, {t_random:.1f} s); min {worst:.4f} vs {r.min():.4f}"
        )


if __name__ == "__main__":
    main()
