"""Lunar Lander rollouts: gymnasium's environment against the fast simulator, side by side.

On the same states and uniformly random control sequences (the domain's
``sample_trajectories``), it times the old path (``simulator="gymnasium"``:
``env.reset`` rebuilding the world and terrain, gymnasium's Python ``step``)
and the new one (``simulator="fast"``, :mod:`inquire_opt.domains.lander_fast`),
interleaved in blocks so a busy machine slows both alike, and prints
rollouts per second of each, the speed-up, the mean episode length, and
whether the features are identical (they must be, bit for bit).  The floor
is Box2D's own work: a third pass of the fast simulator times its
``World.Step`` calls alone (the physics both simulators share; what remains
of a rollout is Python around it).

    python benchmarks/bench_lander.py [--states 4] [--rollouts 500] [--quick]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from inquire_opt.domains.lander import LunarLanderDomain  # noqa: E402
from inquire_opt.domains.lander_fast import FastLander  # noqa: E402


class _TimedSteps:
    """A world whose ``Step`` is timed into its simulator's ``step_seconds`` (``_fly`` uses nothing else)."""

    def __init__(self, world, sim: _StepTimedLander) -> None:
        self.world, self.sim = world, sim

    def Step(self, *args) -> None:  # noqa: N802 (Box2D's name)
        t0 = time.perf_counter()
        self.world.Step(*args)
        self.sim.step_seconds += time.perf_counter() - t0


class _StepTimedLander(FastLander):
    """The fast simulator with the seconds of its ``World.Step`` calls summed in ``step_seconds``."""

    step_seconds = 0.0

    def _fly(self, world, lander, st, controls):
        return super()._fly(_TimedSteps(world, self), lander, st, controls)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=4)
    parser.add_argument("--rollouts", type=int, default=500, help="rollouts per state and simulator")
    parser.add_argument("--quick", action="store_true", help="2 states x 100 rollouts")
    args = parser.parse_args(argv)
    n_states, n = (2, 100) if args.quick else (args.states, args.rollouts)
    old, new = LunarLanderDomain(simulator="gymnasium"), LunarLanderDomain(simulator="fast")
    timed = LunarLanderDomain(simulator="fast")
    timed._fast = timed_sim = _StepTimedLander(timed.max_frames, timed.frames_per_segment)
    rng = np.random.default_rng(0)
    states = [old.random_state(rng) for _ in range(n_states)]
    seconds = {"gymnasium": 0.0, "fast": 0.0, "timed": 0.0}
    identical, frames, total = True, 0, 0
    block = 50
    for state in states:
        controls = rng.uniform(-1.0, 1.0, (n, old.n_segments, old.n_u))
        for start in range(0, n, block):
            u = controls[start : start + block]
            phis = {}
            for name, domain in (("gymnasium", old), ("fast", new), ("timed", timed)):
                t0 = time.perf_counter()
                phis[name] = domain.rollout_features(state, u)
                seconds[name] += time.perf_counter() - t0
            identical &= bool(
                np.array_equal(phis["gymnasium"], phis["fast"]) and np.array_equal(phis["fast"], phis["timed"])
            )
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
    step = timed_sim.step_seconds
    print(f"{'World.Step':<12}{total / step:>12.0f}{1e3 * step / total:>12.2f}   (Box2D alone: the floor)")
    print(f"speed-up {seconds['gymnasium'] / seconds['fast']:.2f}x; features identical (bit for bit): {identical}")
    print(
        f"fast simulator / floor {seconds['fast'] / step:.2f}x: {100 * step / seconds['fast']:.0f}% of a rollout is "
        f"Box2D's World.Step ({100 * step / seconds['timed']:.0f}% of the timed pass)"
    )
    if not identical:
        raise SystemExit("the fast simulator's features differ from gymnasium's")


if __name__ == "__main__":
    main()
