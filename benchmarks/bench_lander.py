"""Lunar Lander rollouts: gymnasium's environment against the fast simulator, side by side.

On the same states and uniformly random control sequences (the domain's
``sample_trajectories``), it times the old path (``simulator="gymnasium"``:
``env.reset`` rebuilding the world and terrain, gymnasium's Python ``step``)
and the new one (``simulator="fast"``, :mod:`inquire_opt.domains.lander_fast`),
interleaved in blocks so a busy machine slows both alike, and prints
rollouts per second of each, the speed-up, the mean episode length, and
whether the features are identical (they must be, bit for bit).

    python benchmarks/bench_lander.py [--states 4] [--rollouts 500] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from inquire_opt.domains.lander import LunarLanderDomain  # noqa: E402


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=4)
    parser.add_argument("--rollouts", type=int, default=500, help="rollouts per state and simulator")
    parser.add_argument("--quick", action="store_true", help="2 states x 100 rollouts")
    args = parser.parse_args(argv)
    n_states, n = (2, 100) if args.quick else (args.states, args.rollouts)
    old, new = LunarLanderDomain(simulator="gymnasium"), LunarLanderDomain(simulator="fast")
    rng = np.random.default_rng(0)
    states = [old.random_state(rng) for _ in range(n_states)]
    seconds = {"gymnasium": 0.0, "fast": 0.0}
    identical, frames, total = True, 0, 0
    block = 50
    for state in states:
        controls = rng.uniform(-1.0, 1.0, (n, old.n_segments, old.n_u))
        for start in range(0, n, block):
            u = controls[start : start + block]
            phis = {}
            for name, domain in (("gymnasium", old), ("fast", new)):
                t0 = time.perf_counter()
                phis[name] = domain.rollout_features(state, u)
                seconds[name] += time.perf_counter() - t0
            identical &= bool(np.array_equal(phis["gymnasium"], phis["fast"]))
            total += len(u)
        frames += sum(len(new.rollout(state, x)[1]) - 1 for x in controls[:20])
    mean_frames = frames / (20 * n_states)
    print(
        f"Lunar Lander rollouts: {n_states} states x {n} random control sequences "
        f"(10 segments x 45 frames, mean episode {mean_frames:.0f} frames)"
    )
    print(f"{'simulator':<12}{'rollouts/s':>12}{'ms/rollout':>12}")
    for name in ("gymnasium", "fast"):
        print(f"{name:<12}{total / seconds[name]:>12.0f}{1e3 * seconds[name] / total:>12.2f}")
    print(f"speed-up {seconds['gymnasium'] / seconds['fast']:.2f}x; features identical (bit for bit): {identical}")
    if not identical:
        raise SystemExit("the fast simulator's features differ from gymnasium's")


if __name__ == "__main__":
    main()
