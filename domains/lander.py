"""Lunar Lander (Appendix B.1, domain 3) on gymnasium's continuous LunarLander-v3.

A state is the integer seed of ``env.reset(seed=...)``: it fixes the terrain,
the random initial push and the engines' dispersion noise, so a rollout is
deterministic given the state and the controls.  A trajectory holds
``n_segments`` piecewise-constant actions ``U in [-1, 1]^(S x 2)`` (main
engine, lateral engines), each held for ``frames_per_segment`` frames
(reference: 10 segments over at most 450 frames).  An episode ends early when
the simulator terminates it (crash, leaving the screen, coming to rest), so
trajectories have any length from 1 to S * frames_per_segment frames.

Features (d = 4), from the observations o_1..o_L of the frames simulated
(the pad is the origin of the observation's position), bounded in (0, 1] and
larger for better flying, so the reference ground truth
``[0.55, 0.55, 0.41, 0.48]`` normalised rewards an upright, slow, efficient
landing on the pad:

    phi = [exp(-mean_t |angle_t|),       exp(-mean_t |v_t|),
           exp(-mean_t |p_t|),           exp(-|p_L|)]

Means run over the full horizon t = 1..S * frames_per_segment, an episode
that ended early holding its last observation (a crash keeps its impact
speed, a lander at rest its zero speed, one off screen its position), so
features of any episode length are comparable and a crash on the pad is not
mistaken for a landing.

Trajectory optimisation (``optimal_trajectory``): the cross-entropy method on
the real simulator (Box2D works in float32: finite differences are useless),
``cem_iterations x cem_population`` rollouts, started from the best
``n_starts`` members (under w) of a per-state pool: ``pool_size`` uniformly
random control sequences, ``pool_size / 4`` throttled descents (main engine in
[0, 1], side engines mostly in their dead zone) and 21 constant main-engine
levels.  The pool is a pure function of (domain seed, state) and
is cached per state (LRU of ``pool_cache`` states); the CEM noise is seeded
from (domain seed, state, w), so the optimiser is a pure function of
(state, w).  The result is the best rollout evaluated, so it is never worse
than the pool's best.  With ``warm_start="casadi"`` the starts also include
IPOPT plans for (state, w) on a simplified lander fitted to the simulator
(:mod:`inquire_opt.domains.lander_model`); a plan is only a start, scored on the real
simulator like any other.  It is off by default: measured, a plan costs ~3 s
(two IPOPT solves over 450 model frames) and, open loop, drifts in the real
simulator (one-frame fit error 0.006, but the initial push and dispersion
noise accumulate), scoring below the pool's best.  The random pool is *not*
used in place of fresh samples: ``sample_trajectories`` always rolls out new
random controls.

Distance (corrections): ``||U - U_q||_F / sqrt(S)``, as in the linear system.

Simulator (``simulator``): ``"fast"`` (the default) rolls out with
:class:`~inquire_opt.domains.lander_fast.FastLander`, which builds gymnasium's Box2D
world once per state and steps it without gymnasium's per-step Python work; its
observations are gymnasium's bit for bit (``tests/test_lander_fast.py``), so the
features, records and optimiser are unchanged.  ``"gymnasium"`` steps gymnasium's
environment itself, the reference; rendering always does
(:mod:`inquire_opt.domains.lander_episode`: that episode, and the features of either's).
"""

from __future__ import annotations

import zlib
from collections import Counter, OrderedDict
from typing import ClassVar

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Trajectory, TrajectorySet, unit_rows
from inquire_opt.domains.lander_episode import checked_features, make_env, step_episode
from inquire_opt.errors import ConfigurationError, ShapeError, SolverError
from inquire_opt.solvers.trajectory import cross_entropy

__all__ = ["LunarLanderDomain", "SIMULATORS"]

#: ``"fast"``: :mod:`inquire_opt.domains.lander_fast` (the same observations bit for bit,
#: about twice as fast); ``"gymnasium"``: gymnasium's environment itself (the reference)
SIMULATORS = ("fast", "gymnasium")

_MAX_SEED = 2**31 - 1


class LunarLanderDomain(Domain):
    name = "lander"
    #: the options' ranges (inquire_opt.core.options): sizes bounded before any work starts
    option_ranges: ClassVar[dict] = {
        "seed": (0, 2**63 - 1),
        "n_segments": (1, 100),
        "frames_per_segment": (1, 1000),
        "pool_size": (1, 10**6),
        "pool_cache": (0, 10**5),
        "n_starts": (1, 1000),
        "cem_iterations": (0, 1000),
        "cem_population": (1, 10**5),
        "cem_elites": (1, 10**5),
        "warm_start": ("casadi", "none"),
        "least_factor": (1, 1000),
        "simulator": ("fast", "gymnasium"),
    }
    has_state = True
    #: a correction batch costs N rollouts (~3 s at N = 1000)
    rejection_rounds = 3
    n_u = 2

    def __init__(
        self,
        seed: int = 0,
        n_segments: int = 10,
        frames_per_segment: int = 45,
        pool_size: int = 1000,
        pool_cache: int = 64,
        n_starts: int = 2,
        cem_iterations: int = 4,
        cem_population: int = 40,
        cem_elites: int = 6,
        warm_start: str = "none",
        least_factor: int = 3,
        simulator: str = "fast",
    ) -> None:
        for key, value, lo in (
            ("seed", seed, 0),
            ("n_segments", n_segments, 1),
            ("frames_per_segment", frames_per_segment, 1),
            ("pool_size", pool_size, 1),
            ("pool_cache", pool_cache, 1),
            ("n_starts", n_starts, 1),
            ("cem_iterations", cem_iterations, 0),
            ("cem_population", cem_population, 2),
            ("cem_elites", cem_elites, 1),
            ("least_factor", least_factor, 1),
        ):
            positive_int(f"lander option {key}", value, lo)
        self.seed = int(seed)
        self.n_segments, self.frames_per_segment = int(n_segments), int(frames_per_segment)
        self.max_frames = self.n_segments * self.frames_per_segment
        self.pool_size, self.pool_cache, self.n_starts = int(pool_size), int(pool_cache), int(n_starts)
        self.cem_iterations, self.cem_population = int(cem_iterations), int(cem_population)
        self.cem_elites = min(int(cem_elites), self.cem_population)
        self.least_factor = int(least_factor)
        if warm_start not in ("casadi", "none"):
            raise ConfigurationError(f"lander option warm_start must be 'casadi' or 'none', got {warm_start!r}")
        self.warm_start = warm_start
        if simulator not in SIMULATORS:
            raise ConfigurationError(
                f"lander option simulator must be one of {', '.join(SIMULATORS)}, got {simulator!r}"
            )
        self.simulator = simulator
        self._fast = None
        self._model = None
        self.dim = 4
        self._env = None
        self._pools: OrderedDict = OrderedDict()
        self.stats: Counter = Counter()

    # ----------------------------------------------------------------- states
    def random_state(self, rng: np.random.Generator) -> int:
        return int(rng.integers(0, _MAX_SEED))

    def check_state(self, state) -> int:
        if (
            isinstance(state, (bool, np.bool_))
            or not isinstance(state, (int, np.integer))
            or not 0 <= state <= _MAX_SEED
        ):
            raise ConfigurationError(f"a lander state is an integer reset seed in [0, {_MAX_SEED}], got {state!r}")
        return int(state)

    state_description = "horizontal speed after the initial push"

    def describe_state(self, state) -> float:
        obs = self.rollout(state, np.zeros((self.n_segments, self.n_u)))[1]
        return float(abs(obs[0][2]))  # the reset's observation: x, y, vx, vy, ...

    def random_weights(self, rng: np.random.Generator) -> np.ndarray:
        """The reference ground truth, fixed: ``[0.55, 0.55, 0.41, 0.48]`` normalised."""
        return unit_rows(np.array([[0.55, 0.55, 0.41, 0.48]]))[0]

    # --------------------------------------------------------------- rollouts
    def _make_env(self, render_mode=None):
        """gymnasium's environment (:func:`~inquire_opt.domains.lander_episode.make_env`)."""
        return make_env(render_mode)

    def rollout(
        self, state, controls: np.ndarray, *, env=None, frames: list | None = None
    ) -> tuple[np.ndarray, np.ndarray, str]:
        """One episode: controls (S, 2) -> (phi (4,), observations (L + 1, 8) incl. the reset one, outcome).

        ``outcome`` is "crashed", "left" (off screen), "rested" (landed and asleep)
        or "timeout".  ``frames`` collects rendered frames when ``env`` renders."""
        seed = self.check_state(state)
        u = self._checked_controls(controls)
        return self._rollout(seed, u, env, frames)

    def _checked_controls(self, controls, batch: bool = False) -> np.ndarray:
        """``controls`` as floats, (S, 2) or with ``batch`` (N, S, 2), finite and in [-1, 1]."""
        u = np.asarray(controls, dtype=float)
        if u.shape[int(batch) :] != (self.n_segments, self.n_u) or u.ndim != 2 + int(batch):
            want = f"({'N, ' if batch else ''}{self.n_segments}, {self.n_u})"
            raise ShapeError(f"lander controls must be {want}, got {u.shape}")
        if not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1 + 1e-9):
            raise ConfigurationError("lander controls must be finite and lie in [-1, 1]")
        return u

    def _rollout(self, seed: int, u: np.ndarray, env, frames) -> tuple[np.ndarray, np.ndarray, str]:
        """:meth:`rollout` of a checked state and controls."""
        if env is None and self.simulator == "fast":
            out, outcome = self._fast_lander().run(seed, u, full=True)
        else:
            if env is None:
                env = self._env = self._env or self._make_env()
            out, outcome = step_episode(env, seed, u, self.max_frames, self.frames_per_segment, frames)
        phi, obs = checked_features(out, seed, self.max_frames)
        return phi, obs, outcome

    def _fast_lander(self):
        """The fast simulator (:mod:`inquire_opt.domains.lander_fast`), made on first use."""
        if self._fast is None:
            from inquire_opt.domains.lander_fast import FastLander

            self._fast = FastLander(self.max_frames, self.frames_per_segment)
        return self._fast

    def rollout_features(self, state, controls: np.ndarray) -> np.ndarray:
        """phi (N, 4) of N control sequences (N, S, 2) from ``state`` (checked once, all of them)."""
        seed = self.check_state(state)
        u = self._checked_controls(controls, batch=True)
        return np.array([self._rollout(seed, c, None, None)[0] for c in u]).reshape(-1, self.dim)

    def trajectories(self, state, controls: np.ndarray) -> TrajectorySet:
        controls = np.asarray(controls, dtype=float)
        return TrajectorySet(phi=self.rollout_features(state, controls), state=state, controls=controls)

    def neighbours(self, trajectory, n, rng, *, scale=0.1):
        """Controls perturbed by ``N(0, (2 scale)^2)`` (the control range is 2), clipped to [-1, 1]."""
        u = np.asarray(trajectory.controls, dtype=float)
        noisy = np.clip(u[None] + 2.0 * scale * rng.standard_normal((int(n),) + u.shape), -1.0, 1.0)
        return self.trajectories(trajectory.state, noisy)

    def sample_trajectories(self, state, n: int, rng: np.random.Generator) -> TrajectorySet:
        """N fresh rollouts of uniformly random controls (observations are not kept:
        ``rollout(state, t.controls)`` replays a trajectory exactly)."""
        self.check_sample_count(n)
        self.check_state(state)
        u = rng.uniform(-1.0, 1.0, (int(n), self.n_segments, self.n_u))
        return TrajectorySet(phi=self.rollout_features(state, u), state=state, controls=u)

    # ------------------------------------------------------------ optimiser
    def _pool(self, state: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The per-state pool: random controls, their features, and the state's first
        observation (cached; a pure function of the state)."""
        if state in self._pools:
            self._pools.move_to_end(state)
            return self._pools[state]
        u = self._pool_controls(np.random.default_rng(np.random.SeedSequence([self.seed, state, 0x9001])))
        entry = (u, self.rollout_features(state, u), self.rollout(state, u[0])[1][0])
        self._pools[state] = entry
        self.stats["pool_builds"] += 1
        if len(self._pools) > self.pool_cache:
            self._pools.popitem(last=False)
        return entry

    def _pool_controls(self, rng: np.random.Generator) -> np.ndarray:
        """The pool's control sequences (pool_size * 5 / 4 + 21, S, 2): uniformly random, throttled
        descents, then the constant main-engine levels."""
        shape = (self.n_segments, self.n_u)
        return np.concatenate(
            [
                rng.uniform(-1.0, 1.0, (self.pool_size,) + shape),
                # throttled descents: main engine in [0, 1], side engines mostly in their dead zone (|a| < 0.5)
                np.stack(
                    [
                        rng.uniform(0.0, 1.0, (self.pool_size // 4,) + shape[:1]),
                        rng.uniform(-0.7, 0.7, (self.pool_size // 4,) + shape[:1]),
                    ],
                    axis=-1,
                ),
                # constant main engine, no side engine
                np.stack(
                    [np.repeat(np.linspace(-1, 1, 21)[:, None], self.n_segments, 1), np.zeros((21, self.n_segments))],
                    -1,
                ),
            ]
        )

    @property
    def model(self):
        """The simplified lander (fitted to this simulator on first use, see ``lander_model``)."""
        if self._model is None:
            from inquire_opt.domains.lander_model import SimplifiedLander

            self._model = SimplifiedLander.fit(self, np.random.default_rng(np.random.SeedSequence([self.seed, 0xF17])))
        return self._model

    def _optimise(self, state, w: np.ndarray, iterations: int | None = None) -> Trajectory:
        seed = self.check_state(state)
        w = self.check_weights(w)
        pool_u, pool_phi, obs0 = self._pool(seed)
        r = pool_phi @ w
        order = np.argsort(-r)[: self.n_starts]
        starts, incumbent = pool_u[order], (pool_u[order[0]], float(r[order[0]]))
        if self.warm_start == "casadi":
            plans = self.model.plans(obs0, w)
            if len(plans):
                plan_r = self.rollout_features(seed, plans) @ w
                starts = np.concatenate([plans, starts[: max(1, self.n_starts - len(plans))]])
                self.stats["optimizer_plans"] += len(plans)
                if plan_r.max() > incumbent[1]:
                    incumbent = (plans[int(np.argmax(plan_r))], float(plan_r.max()))
                    self.stats["optimizer_plan_beat_pool"] += 1
        key = zlib.crc32(np.ascontiguousarray(w, dtype=float).tobytes())
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, seed, key]))
        result = cross_entropy(
            lambda u: self.rollout_features(seed, u) @ w,
            starts,
            lower=-1.0,
            upper=1.0,
            rng=rng,
            iterations=self.cem_iterations if iterations is None else iterations,
            population=self.cem_population,
            elites=self.cem_elites,
            init_std=0.4,
            incumbent=incumbent,
        )
        self.stats["optimizer_calls"] += 1
        self.stats["optimizer_rollouts"] += result.evaluations
        phi, obs, outcome = self.rollout(seed, result.controls)
        if abs(float(phi @ w) - result.score) > 1e-9:  # determinism guard
            raise SolverError(f"lander rollout from state {seed} is not reproducible ({phi @ w} vs {result.score})")
        return Trajectory(phi=phi, state=state, controls=result.controls, states=obs)

    def optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The best trajectory found for ``phi . w`` (CEM on the simulator, see module docstring)."""
        return self._optimise(state, self.check_weights(w))

    def least_optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The worst trajectory found for ``phi . w`` (the optimiser on ``-w``).  Algorithm 3
        needs it once per test state (t_min), so it gets ``least_factor`` times the CEM iterations."""
        return self._optimise(state, -self.check_weights(w), iterations=self.least_factor * self.cem_iterations)

    def distance(self, trajectories: TrajectorySet, reference: Trajectory) -> np.ndarray:
        diff = np.asarray(trajectories.controls) - np.asarray(reference.controls)[None]
        return np.sqrt(np.sum(diff**2, axis=(1, 2)) / self.n_segments)

    # ---------------------------------------------------------------- people
    def render(self, trajectory: Trajectory, *, w=None, ax=None, n_frames: int = 6):
        """A filmstrip of ``n_frames`` frames (render_mode="rgb_array") spread over the episode.

        With ``ax`` given, one image is drawn there: the frames side by side."""
        import matplotlib.pyplot as plt

        if trajectory.controls is None:
            raise ConfigurationError("rendering a lander trajectory replays its controls: this one has none")
        env = self._make_env("rgb_array")
        frames: list = []
        try:
            phi, obs, outcome = self.rollout(trajectory.state, trajectory.controls, env=env, frames=frames)
        finally:
            env.close()
        pick = np.unique(np.linspace(0, len(frames) - 1, max(1, int(n_frames))).round().astype(int))
        strip = np.concatenate([frames[i] for i in pick], axis=1)
        if ax is None:
            fig, ax = plt.subplots(figsize=(2.2 * len(pick), 2.0))
        else:
            fig = ax.figure
        ax.imshow(strip)
        ax.set_xticks([(k + 0.5) * frames[0].shape[1] for k in range(len(pick))])
        ax.set_xticklabels([f"frame {i}" for i in pick], fontsize=7)
        ax.set_yticks([])
        title = f"lander, state {trajectory.state}: {outcome} after {len(obs) - 1} frames"
        if w is not None:
            title += f", reward phi.w = {float(phi @ self.check_weights(w)):.4f}"
        ax.set_title(title, fontsize=9)
        return fig

    def __repr__(self) -> str:
        return f"LunarLanderDomain(seed={self.seed}, n_segments={self.n_segments}, frames_per_segment={self.frames_per_segment})"
