"""Any gymnasium environment plus a feature function is a domain (issue 25).

``GymnasiumDomain(env="Pendulum-v1", features="mylab.pendulum:features")``, or on the command
line ``inquire-opt run --domain gymnasium --domain-option env=Pendulum-v1
--domain-option features=mylab.pendulum:features``.  ``env`` is an id for ``gymnasium.make``,
gymnasium's ``"module:EnvId"`` (the module is imported first, so it can register its own
environment) or, from Python, a factory called as ``factory(render_mode=...)``; ``env_options``
are passed to it.  Strings travel with a configuration to worker processes; a factory or a
function does not (use the string forms for parallel campaigns).

- **States** are reset seeds: ``env.reset(seed=s)``.
- **A trajectory** is the control sequence from that state, piecewise constant over ``segments``
  segments of the ``horizon`` steps (default: the environment's ``max_episode_steps``; a longer
  horizon lifts the time limit to it; segments default to ``ceil(horizon / 25)`` between 1 and 10).  Controls ``U`` (S, k): for a
  ``Box`` action space ``U in [-1, 1]`` mapped affinely onto its bounds; for ``Discrete`` (k = 1)
  and 1-D ``MultiDiscrete`` spaces the integers ``0 .. n - 1`` (the action is ``start + U``).
  Any other space is refused, naming it.  An episode ends at the horizon or when the
  environment terminates or truncates it, so rollouts have any length L from 1 to H.
- **Features**: ``features(observations, actions)`` with one rollout's arrays, observations
  (L + 1, ...) from the reset observation on, actions (L, ...) as the environment received them,
  returns phi (d,); d is found by calling it once.  Features must handle any length L.  There
  is no batched variant: measured on Pendulum-v1 (``benchmarks/bench_gymnasium.py``), a
  NumPy feature function costs about 1% of a rollout, the 200 ``env.step`` calls the rest.
  Without ``features``, a generic default: ``mean_t exp(-|o_t,i|)`` per observation dimension
  and ``mean_t exp(-|a_t,j|)`` per action dimension (closeness to the origin, small effort).
- **Determinism**: a trajectory is replayed from (seed, controls), never stored; on
  construction one random control sequence is replayed twice, with another between, and a
  difference in any observation is a :class:`ConfigurationError`.
- **Optimal and least-optimal trajectories**: the cross-entropy method over the segments
  (:mod:`inquire_opt.domains.gymnasium_optimise`; categorical for discrete actions), started
  from the best ``n_starts`` of a per-state pool of ``pool_size`` random and the constant control
  sequences (21 levels; discrete: every value), ``cem_iterations x cem_population`` rollouts
  (``least_factor`` times the iterations for the least optimal one), then ``polish_rounds`` rounds
  of ``cem_population`` local steps from the best found.  The CEM noise is seeded from (seed, state, w): the
  optimiser is a pure function of (state, w), and never worse than the pool's best.
- **Corrections**: distance over the controls (Box: ``||U - U'||_F / sqrt(S)``; discrete: the
  fraction of entries that differ); ``neighbours`` perturb them.
- **People**: :meth:`frames` gives the ``render_mode="rgb_array"`` frames of a rollout (None when
  the environment cannot render them), :meth:`observations` its observations, ``feature_names``
  the bars' labels; :meth:`render` draws a filmstrip (or the observations over time) and the
  features as bars.
"""

from __future__ import annotations

import warnings
import zlib
from collections import Counter, OrderedDict
from typing import Any

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Trajectory, TrajectorySet, unit_rows
from inquire_opt.domains.gymnasium_env import (
    Replayer,
    check_phi,
    check_replays_match,
    controls_for,
    default_horizon,
    default_segments,
    env_factory,
    resolve_features,
)
from inquire_opt.domains.gymnasium_optimise import optimise_controls
from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = ["GymnasiumDomain", "closeness_features"]

_MAX_SEED = 2**31 - 1


def closeness_features(observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The default features: ``mean_t exp(-|o_t,i|)`` over the observations after the reset, per
    dimension, then ``mean_t exp(-|a_t,j|)`` per action dimension."""
    obs = np.asarray(observations, dtype=float).reshape(len(observations), -1)[1:]
    act = np.asarray(actions, dtype=float).reshape(len(actions), -1)
    return np.concatenate([np.exp(-np.abs(obs)).mean(axis=0), np.exp(-np.abs(act)).mean(axis=0)])


#: the integer options and their least values
_INTEGER_OPTIONS = (
    ("seed", 0),
    ("pool_size", 1),
    ("pool_cache", 1),
    ("n_starts", 1),
    ("cem_iterations", 0),
    ("cem_population", 2),
    ("cem_elites", 1),
    ("least_factor", 1),
    ("polish_rounds", 0),
    ("rejection_rounds", 1),
)


def _check_options(options: dict[str, Any]) -> None:
    """The integer options in their ranges, ``env_options`` a dict (or None)."""
    for key, lo in _INTEGER_OPTIONS:
        positive_int(f"gymnasium option {key}", options[key], lo)
    env_options = options["env_options"]
    if env_options is not None and not isinstance(env_options, dict):
        raise ConfigurationError(
            f"gymnasium option env_options must be a dict of keyword arguments, got {env_options!r}"
        )


class GymnasiumDomain(Domain):
    """A gymnasium environment and a feature function as a domain (see the module docstring)."""

    name = "gymnasium"
    has_state = True
    state_description = ""

    def __init__(
        self,
        env: Any = "Pendulum-v1",
        features: Any = None,
        *,
        env_options: dict | None = None,
        horizon: int | None = None,
        segments: int | None = None,
        seed: int = 0,
        weights: Any = None,
        feature_names: Any = None,
        pool_size: int = 200,
        pool_cache: int = 32,
        n_starts: int = 2,
        cem_iterations: int = 6,
        cem_population: int = 48,
        cem_elites: int = 6,
        least_factor: int = 2,
        polish_rounds: int = 2,
        rejection_rounds: int = 3,
    ) -> None:
        self._options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        _check_options(self._options)
        self.seed, self.n_starts = int(seed), int(n_starts)
        self.pool_size, self.pool_cache = int(pool_size), int(pool_cache)
        # an option here: each instance sets what Domain declares as a class-level default (a ClassVar)
        self.rejection_rounds = int(rejection_rounds)  # type: ignore[misc]
        self.polish_rounds = int(polish_rounds)
        self.cem_iterations, self.cem_population = int(cem_iterations), int(cem_population)
        self.cem_elites, self.least_factor = min(int(cem_elites), self.cem_population), int(least_factor)
        self.env_id = env if isinstance(env, str) else getattr(env, "__name__", type(env).__name__)
        self._make = env_factory(env, env_options)
        self._features = closeness_features if features is None else resolve_features(features)
        probe = self._open_probe(env, env_options, horizon)
        self.segments = self._segment_count(segments)
        self.n_segments = self.segments
        self._adopt_probe(probe)
        self._pools: OrderedDict = OrderedDict()
        self.stats: Counter = Counter()
        self.dim = int(self._check_determinism().size)
        self._weights = self._weights_option(weights)
        self.feature_names = self._feature_names(feature_names)

    # ----------------------------------------------------------- construction
    def _open_probe(self, env: Any, env_options: dict | None, horizon: int | None) -> Any:
        """The first environment: it gives the controls and the horizon (gymnasium's time limit is
        lifted to a longer horizon by remaking the environment); returned to be kept by the replayer."""
        probe = self._make(None)
        self.controls = controls_for(probe.action_space)
        self.horizon = (
            default_horizon(probe) if horizon is None else positive_int("gymnasium option horizon", horizon, 1)
        )
        limit = getattr(getattr(probe, "spec", None), "max_episode_steps", None)
        if isinstance(env, str) and limit is not None and self.horizon > limit:  # TimeLimit would cut it short
            probe.close()
            self._make = env_factory(env, {**(env_options or {}), "max_episode_steps": self.horizon})
            probe = self._make(None)
        return probe

    def _segment_count(self, segments: int | None) -> int:
        """The ``segments`` option checked against the horizon (default: :func:`default_segments`)."""
        count = (
            default_segments(self.horizon)
            if segments is None
            else positive_int("gymnasium option segments", segments, 1)
        )
        if count > self.horizon:
            raise ConfigurationError(f"gymnasium option segments ({count}) exceeds the horizon ({self.horizon})")
        return count

    def _adopt_probe(self, probe: Any) -> None:
        """What the probe environment tells (render modes and speed, spaces); the replayer steps it."""
        metadata = getattr(probe, "metadata", None) or {}
        modes = tuple(metadata.get("render_modes", ()) or ())
        self.renders_frames = "rgb_array" in modes
        self.render_fps = int(metadata.get("render_fps", 30) or 30)
        self.observation_space, self.action_space = probe.observation_space, probe.action_space
        self._replayer = Replayer(self._make, self.controls, self.horizon, self.segments)
        self._replayer._env = probe
        self._render_env: Any = None

    def _weights_option(self, weights: Any) -> np.ndarray | None:
        """The ``weights`` option normalised (None when not given): ``dim`` finite numbers, not all 0."""
        if weights is None:
            return None
        w = np.asarray(weights, dtype=float)
        if w.shape != (self.dim,) or not np.all(np.isfinite(w)) or not np.any(w):
            raise ConfigurationError(
                f"gymnasium option weights must be {self.dim} finite numbers, not all 0, got {weights!r}"
            )
        return unit_rows(w[None])[0]

    def _feature_names(self, feature_names: Any) -> list[str]:
        """The bars' labels: the ``feature_names`` option, else the feature function's
        ``feature_names`` attribute, else "feature 1" .. "feature d"."""
        names = feature_names if feature_names is not None else getattr(self._features, "feature_names", None)
        if names is not None and (isinstance(names, str) or len(list(names)) != self.dim):
            raise ConfigurationError(f"feature_names must name the {self.dim} features, got {names!r}")
        return [str(n) for n in names] if names is not None else [f"feature {i + 1}" for i in range(self.dim)]

    def _check_determinism(self) -> np.ndarray:
        """One random control sequence replayed twice, another between (:func:`check_replays_match`);
        returns the first rollout's phi, whose size is the feature dimension."""
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0xDE7E]))
        state = self.random_state(rng)
        u, other = self.controls.random(2, self.segments, rng)
        first = self._replayer.run(state, u)
        self._replayer.run(state, other)
        check_replays_match(first, self._replayer.run(state, u), f"env={self.env_id!r}", state)
        return check_phi(self._features(first[0], first[1]), None, f"env={self.env_id!r}, first rollout")

    def __reduce__(self):  # environments and closures do not pickle: a copy is rebuilt from the options
        return (_rebuild, (type(self), self._options))

    # ----------------------------------------------------------------- states
    def random_state(self, rng: np.random.Generator) -> int:
        return int(rng.integers(0, _MAX_SEED))

    def check_state(self, state) -> int:
        if (
            isinstance(state, (bool, np.bool_))
            or not isinstance(state, (int, np.integer))
            or not 0 <= state <= _MAX_SEED
        ):
            raise ConfigurationError(f"a gymnasium state is an integer reset seed in [0, {_MAX_SEED}], got {state!r}")
        return int(state)

    def random_weights(self, rng: np.random.Generator) -> np.ndarray:
        """The ``weights`` option (normalised) when given, else a uniformly random unit vector."""
        if self._weights is not None:
            return self._weights.copy()
        return unit_rows(rng.standard_normal((1, self.dim)))[0]

    # --------------------------------------------------------------- rollouts
    def _controls(self, controls, batch: bool) -> np.ndarray:
        u = np.asarray(controls, dtype=float)
        shape = (self.segments, self.controls.width)
        if (u.shape[1:] if batch else u.shape) != shape or (batch and u.ndim != 3):
            raise ShapeError(
                f"gymnasium controls must be {'(N, ' if batch else '('}{shape[0]}, {shape[1]}), got {u.shape}"
            )
        self.controls.check(u)
        return u

    def rollout(self, state, controls, *, env=None, frames: list | None = None, every: int = 1):
        """One episode: controls (S, k) -> (phi (d,), observations (L + 1, ...), actions (L, ...))."""
        seed = self.check_state(state)
        obs, act, _ = self._replayer.run(seed, self._controls(controls, False), env=env, frames=frames, every=every)
        return check_phi(self._features(obs, act), self.dim, f"state {seed}"), obs, act

    def rollout_features(self, state, controls) -> np.ndarray:
        """phi (N, d) of N control sequences (N, S, k) from ``state``."""
        seed = self.check_state(state)
        u = self._controls(controls, True)
        run, feats, dim = self._replayer.run, self._features, self.dim
        out = np.empty((len(u), dim))
        for i, row in enumerate(u):
            obs, act, _ = run(seed, row)
            out[i] = check_phi(feats(obs, act), dim, f"state {seed}")
        self.stats["rollouts"] += len(u)
        return out

    def trajectories(self, state, controls) -> TrajectorySet:
        controls = np.asarray(controls, dtype=float)
        return TrajectorySet(phi=self.rollout_features(state, controls), state=state, controls=controls)

    def sample_trajectories(self, state, n: int, rng: np.random.Generator) -> TrajectorySet:
        """N rollouts of uniformly random controls (observations are not kept: ``rollout(state,
        t.controls)`` replays a trajectory exactly)."""
        self.check_sample_count(n)
        self.check_state(state)
        return self.trajectories(state, self.controls.random(n, self.segments, rng))

    def neighbours(self, trajectory, n, rng, *, scale=0.1):
        """The controls perturbed (Box: ``N(0, (2 scale)^2)`` noise, clipped; discrete: each entry
        redrawn to another value with probability ``scale``, at least one per neighbour)."""
        u = self._controls(trajectory.controls, False)
        return self.trajectories(trajectory.state, self.controls.perturb(u, int(n), float(scale), rng))

    def distance(self, trajectories: TrajectorySet, reference: Trajectory) -> np.ndarray:
        return self.controls.distance(
            np.asarray(trajectories.controls, dtype=float), np.asarray(reference.controls, dtype=float)
        )

    # ------------------------------------------------------------ optimiser
    def _pool(self, state: int) -> tuple[np.ndarray, np.ndarray]:
        """The per-state pool (controls, features): a pure function of (seed, state), cached."""
        if state in self._pools:
            self._pools.move_to_end(state)
            return self._pools[state]
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, state, 0x9001]))
        const = np.repeat(self.controls.constant_starts()[:, None, :], self.segments, axis=1)
        u = np.concatenate([self.controls.random(self.pool_size, self.segments, rng), const])
        entry = (u, self.rollout_features(state, u))
        self._pools[state] = entry
        self.stats["pool_builds"] += 1
        if len(self._pools) > self.pool_cache:
            self._pools.popitem(last=False)
        return entry

    def _optimise(self, state, w: np.ndarray, iterations: int) -> Trajectory:
        seed = self.check_state(state)
        pool_u, pool_phi = self._pool(seed)
        key = zlib.crc32(np.ascontiguousarray(w, dtype=float).tobytes())
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, seed, key]))
        result = optimise_controls(
            lambda u: self.rollout_features(seed, u) @ w,
            self.controls,
            pool_u,
            pool_phi @ w,
            rng=rng,
            n_starts=self.n_starts,
            iterations=iterations,
            population=self.cem_population,
            elites=self.cem_elites,
            polish_rounds=self.polish_rounds,
        )
        self.stats["optimizer_calls"] += 1
        self.stats["optimizer_rollouts"] += result.evaluations
        u = np.asarray(result.controls, dtype=float)
        return Trajectory(phi=self.rollout_features(seed, u[None])[0], state=state, controls=u)

    def optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The best trajectory found for ``phi . w`` (the CEM, see the module docstring)."""
        return self._optimise(state, self.check_weights(w), self.cem_iterations)

    def least_optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The worst found (the CEM on ``-w``, ``least_factor`` times the iterations)."""
        return self._optimise(state, -self.check_weights(w), self.least_factor * self.cem_iterations)

    # ---------------------------------------------------------------- people
    def frames(self, trajectory: Trajectory, *, every: int = 1) -> list | None:
        """The rollout's ``render_mode="rgb_array"`` frames (after the reset and every ``every``-th
        step, and the last), or None when the environment cannot render them."""
        if not self.renders_frames:
            return None
        if self._render_env is None:
            self._render_env = self._make("rgb_array")
        out: list = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # pygame's import, on first render
            self.rollout(
                trajectory.state, trajectory.controls, env=self._render_env, frames=out, every=max(1, int(every))
            )
        return [np.asarray(f) for f in out if f is not None]

    def observations(self, trajectory: Trajectory) -> np.ndarray:
        """The rollout's observations (L + 1, obs size), flattened per step."""
        obs = self.rollout(trajectory.state, trajectory.controls)[1]
        return np.asarray(obs, dtype=float).reshape(len(obs), -1)

    def control_editor(self) -> dict:
        """How a person sets controls: one slider per segment and action channel, in the
        controls' range (Box: [-1, 1], step 0.05; discrete: the integers 0 .. n - 1)."""
        c = self.controls
        return {
            "kind": "sliders",
            "segments": self.segments,
            "channels": list(c.channels),
            "low": c.lower,
            "high": c.upper,
            "step": 1 if c.discrete else 0.05,
        }

    def render(self, trajectory: Trajectory, *, w=None, ax=None, n_frames: int = 5):
        """A filmstrip of ``n_frames`` frames (or the observations over time, when the environment
        cannot render frames) and the features as bars; the reward in the title with ``w``."""
        from inquire_opt.domains.gymnasium_render import render_figure

        return render_figure(self, trajectory, w=w, ax=ax, n_frames=n_frames)

    def __repr__(self) -> str:
        return (
            f"GymnasiumDomain(env={self.env_id!r}, horizon={self.horizon}, segments={self.segments}, "
            f"d={self.dim}, actions={self.controls.kind})"
        )


def _rebuild(cls, options: dict) -> GymnasiumDomain:
    return cls(**options)
