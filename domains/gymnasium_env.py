"""The environment side of :class:`~inquire_opt.domains.gymnasium.GymnasiumDomain`: building the
environment, the user's feature function, the action-space adapters and deterministic replays.

- :func:`env_factory`: ``"Pendulum-v1"``, gymnasium's ``"module:EnvId"`` (the module is imported
  first, so it can register its own environment) or a callable ``factory(render_mode=...)``
  -> a function ``make(render_mode)`` building a fresh environment;
- :func:`resolve_features`: a callable or a ``"package.module:function"`` reference;
- :class:`BoxControls`, :class:`DiscreteControls` (also ``MultiDiscrete``): how a trajectory's
  controls, an array ``U`` of shape (S, k), become the environment's actions, how random
  controls are drawn, perturbed and compared (:func:`controls_for` picks one, or refuses the
  space naming it);
- :class:`Replayer`: one rollout from ``(reset seed, controls)``, the controls held piecewise
  constant over the segments; an episode ends at the horizon or when the environment
  terminates or truncates it; :func:`check_replays_match` refuses an environment whose two
  replays of one control sequence differ.
"""

from __future__ import annotations

import importlib
import inspect
import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = [
    "env_factory",
    "resolve_features",
    "controls_for",
    "BoxControls",
    "DiscreteControls",
    "Replayer",
    "segment_index",
    "check_replays_match",
]


def _quiet_import(module: str):
    # Box2D's SWIG bindings (and pygame) warn while importing; under warnings-as-errors they crash
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return importlib.import_module(module)


def env_factory(env: Any, env_options: dict | None = None) -> Callable[[str | None], Any]:
    """``make(render_mode)`` -> a new environment, for an id, ``"module:EnvId"`` or a factory."""
    options = dict(env_options or {})
    if isinstance(env, str):
        if not env.strip():
            raise ConfigurationError("gymnasium option env is empty: give an id such as 'Pendulum-v1'")
        gym = _quiet_import("gymnasium")

        def make(render_mode=None):
            kwargs = dict(options)
            if render_mode is not None:
                kwargs["render_mode"] = render_mode
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                try:
                    return gym.make(env, **kwargs)
                except gym.error.Error as exc:
                    raise ConfigurationError(f"gymnasium cannot make env={env!r}: {exc}") from None
                except ModuleNotFoundError as exc:
                    raise ConfigurationError(f"env={env!r}: cannot import its module ({exc})") from None

        return make
    if callable(env) and (isinstance(env, type) or not hasattr(env, "step")):

        def make(render_mode=None):
            kwargs = dict(options)
            if render_mode is not None:
                kwargs["render_mode"] = render_mode
            return env(**kwargs)

        return make
    raise ConfigurationError(
        f"gymnasium option env must be an environment id ('Pendulum-v1', 'module:EnvId') or a factory "
        f"called as factory(render_mode=...), got {env!r:.80}"
    )


def resolve_features(features: Any) -> Callable:
    """The feature function: a callable, or ``"package.module:function"`` imported."""
    if callable(features):
        return features
    if isinstance(features, str):
        module, sep, attr = features.partition(":")
        if not sep or not module or not attr:
            raise ConfigurationError(f"gymnasium option features must be 'package.module:function', got {features!r}")
        try:
            mod = _quiet_import(module)
        except ImportError as exc:
            raise ConfigurationError(f"features={features!r}: cannot import {module!r} ({exc})") from None
        fn = mod
        for part in attr.split("."):
            fn = getattr(fn, part, None)
        if not callable(fn):
            raise ConfigurationError(f"features={features!r}: {module} has no function {attr!r}")
        return fn
    raise ConfigurationError(
        f"gymnasium option features must be a function or 'package.module:function', got {features!r:.80}"
    )


def segment_index(horizon: int, segments: int) -> np.ndarray:
    """The segment (H,) each of the ``horizon`` steps holds: as equal lengths as possible."""
    return (np.arange(horizon) * segments) // horizon


class BoxControls:
    """A ``Box`` action space: controls ``U in [-1, 1]^(S x k)`` (k = the action's size), mapped
    affinely onto ``[low, high]``; distance ``||U - U'||_F / sqrt(S)``; neighbours add
    ``N(0, (2 scale)^2)`` noise and clip."""

    kind = "box"
    discrete = False
    lower, upper = -1.0, 1.0

    def __init__(self, space) -> None:
        low, high = np.asarray(space.low, dtype=float).ravel(), np.asarray(space.high, dtype=float).ravel()
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ConfigurationError(
                f"the action space {space} has unbounded dimensions: controls need finite bounds "
                "(wrap the environment in gymnasium.wrappers.ClipAction or RescaleAction)"
            )
        self.space, self.shape, self.dtype = space, tuple(space.shape), space.dtype
        self.low, self.high = low, high
        self.width = int(low.size)
        self.channels = tuple(f"action {i + 1}" for i in range(self.width))

    def random(self, n: int, segments: int, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-1.0, 1.0, (int(n), segments, self.width))

    def check(self, u: np.ndarray) -> None:
        if not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1 + 1e-9):
            raise ConfigurationError(
                f"Box controls must be finite and lie in [-1, 1], got range [{np.min(u):.4g}, {np.max(u):.4g}]"
            )

    def actions(self, u: np.ndarray) -> list:
        """The environment's action (in its dtype) for each segment's row of ``u`` (S, k)."""
        a = self.low + (np.clip(u, -1.0, 1.0) + 1.0) * 0.5 * (self.high - self.low)
        return [np.asarray(row, dtype=self.dtype).reshape(self.shape) for row in a]

    def distance(self, u: np.ndarray, ref: np.ndarray) -> np.ndarray:
        return np.sqrt(np.sum((u - ref[None]) ** 2, axis=(1, 2)) / u.shape[1])

    def perturb(self, u: np.ndarray, n: int, scale: float, rng: np.random.Generator) -> np.ndarray:
        return np.clip(u[None] + 2.0 * scale * rng.standard_normal((int(n),) + u.shape), -1.0, 1.0)

    def constant_starts(self) -> np.ndarray:
        """Constant control sequences (C, k): 21 levels in [-1, 1] on every channel together, and with
        k > 1 each channel alone at -1 and 1 (the others 0).  A chaotic rollout (a pendulum) can
        have its best plan near a constant one that random sequences almost never come close to."""
        levels = [np.full(self.width, v) for v in np.linspace(-1.0, 1.0, 21)]
        if self.width > 1:
            levels += [np.where(np.arange(self.width) == j, v, 0.0) for j in range(self.width) for v in (-1.0, 1.0)]
        return np.stack(levels)


class DiscreteControls:
    """``Discrete(n)`` (k = 1) or a 1-D ``MultiDiscrete(nvec)`` (k = len(nvec)): controls are the
    integers ``U[s, j] in {0, .., n_j - 1}`` (stored as floats), the action ``start + U``;
    distance: the fraction of entries that differ (Hamming / (S k)); neighbours redraw each entry
    with probability ``scale`` (at least one) to another value."""

    kind = "discrete"
    discrete = True

    def __init__(self, space, multi: bool) -> None:
        self.space, self.multi = space, multi
        if multi:
            if len(space.nvec.shape) != 1:
                raise ConfigurationError(f"only 1-D MultiDiscrete action spaces are supported, got {space}")
            self.n = np.asarray(space.nvec, dtype=int)
            self.start = np.asarray(space.start, dtype=int)
        else:
            self.n, self.start = np.array([int(space.n)]), np.array([int(space.start)])
        self.width = int(self.n.size)
        self.lower, self.upper = 0.0, float(self.n.max() - 1)
        self.channels = tuple(f"action {i + 1}" for i in range(self.width)) if multi else ("action",)

    def random(self, n: int, segments: int, rng: np.random.Generator) -> np.ndarray:
        return np.floor(rng.random((int(n), segments, self.width)) * self.n).astype(float)

    def check(self, u: np.ndarray) -> None:
        if not np.all(np.isfinite(u)) or np.any(u != np.round(u)) or np.any(u < 0) or np.any(u >= self.n):
            raise ConfigurationError(
                f"discrete controls must be integers in [0, n) with n = {self.n.tolist()}, "
                f"got values {np.unique(u)[:8].tolist()}"
            )

    def actions(self, u: np.ndarray) -> list:
        ints = u.astype(np.int64) + self.start
        if self.multi:
            return [np.asarray(row, dtype=self.space.dtype) for row in ints]
        return [np.int64(row[0]) for row in ints]

    def distance(self, u: np.ndarray, ref: np.ndarray) -> np.ndarray:
        return np.mean(u != ref[None], axis=(1, 2))

    def perturb(self, u: np.ndarray, n: int, scale: float, rng: np.random.Generator) -> np.ndarray:
        out = np.repeat(u[None], int(n), axis=0)
        flip = rng.random(out.shape) < scale
        none = ~flip.reshape(int(n), -1).any(axis=1)
        flat = flip.reshape(int(n), -1)
        flat[none, rng.integers(0, flat.shape[1], int(none.sum()))] = True  # at least one change each
        flip = flat.reshape(out.shape)
        shift = 1 + np.floor(rng.random(out.shape) * np.maximum(self.n - 1, 1))  # another value, uniformly
        moved = np.mod(out + shift, self.n)
        ok = self.n > 1
        return np.where(flip & ok, moved, out)

    def constant_starts(self) -> np.ndarray:
        return np.stack([np.minimum(v, self.n - 1) for v in range(int(self.n.max()))]).astype(float)


def controls_for(space) -> BoxControls | DiscreteControls:
    """The adapter of an action space, or a :class:`ConfigurationError` naming a space it cannot hold."""
    spaces = _quiet_import("gymnasium.spaces")
    if isinstance(space, spaces.Box):
        return BoxControls(space)
    if isinstance(space, spaces.Discrete):
        return DiscreteControls(space, multi=False)
    if isinstance(space, spaces.MultiDiscrete):
        return DiscreteControls(space, multi=True)
    raise ConfigurationError(
        f"GymnasiumDomain supports Box, Discrete and MultiDiscrete action spaces, not {space!r} "
        f"({type(space).__name__}); flatten it with a wrapper first"
    )


def accepts_render_mode(factory: Callable) -> bool:
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return True
    return "render_mode" in params or any(p.kind == p.VAR_KEYWORD for p in params.values())


class Replayer:
    """Rollouts of one environment: ``run(seed, controls)`` -> (observations (L + 1, ...) with the
    reset observation, actions (L, ...), ended early?).  The controls (S, k) are held over
    ``segment_index(horizon, S)``; L <= horizon.  ``frames`` collects ``env.render()`` after the
    reset and after every ``every``-th step (and the last)."""

    def __init__(self, make: Callable, controls, horizon: int, segments: int) -> None:
        self.make, self.controls = make, controls
        self.horizon, self.segments = int(horizon), int(segments)
        self.segment_of = segment_index(self.horizon, self.segments).tolist()
        self._env = None

    @property
    def env(self):
        if self._env is None:
            self._env = self.make(None)
        return self._env

    def close(self) -> None:
        if self._env is not None:
            self._env.close()
            self._env = None

    def __getstate__(self) -> dict:  # environments do not pickle: a copy makes its own
        return {**self.__dict__, "_env": None}

    def run(self, seed: int, u: np.ndarray, *, env=None, frames: list | None = None, every: int = 1):
        env = self.env if env is None else env
        acts = self.controls.actions(u)
        seg = self.segment_of
        obs0, _ = env.reset(seed=int(seed))
        observations, actions = [obs0], []
        if frames is not None:
            frames.append(env.render())
        ended = False
        for t in range(self.horizon):
            a = acts[seg[t]]
            obs, _, terminated, truncated, _ = env.step(a)
            observations.append(obs)
            actions.append(a)
            ended = bool(terminated or truncated)
            if frames is not None and (t % every == every - 1 or ended or t == self.horizon - 1):
                frames.append(env.render())
            if ended:
                break
        try:
            obs_arr = np.asarray(observations)
        except ValueError:
            obs_arr = None
        if obs_arr is None or obs_arr.dtype == object or not np.issubdtype(obs_arr.dtype, np.number):
            raise ConfigurationError(
                f"GymnasiumDomain needs numeric array observations (a Box or Discrete observation space); "
                f"{env.observation_space} gives {type(obs0).__name__}: flatten it with a wrapper"
            )
        return obs_arr, np.asarray(actions), ended and len(actions) < self.horizon


def check_replays_match(first: tuple, second: tuple, what_env: str, seed: int) -> None:
    """Two replays ``(observations, actions, ...)`` of one control sequence from ``reset(seed=seed)``
    must be equal (NaN equal to NaN); a difference is a :class:`ConfigurationError` naming the first
    step where they part."""
    for what, a, b in (("observations", first[0], second[0]), ("actions", first[1], second[1])):
        if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
            where = (
                ("lengths " + f"{len(a)} and {len(b)}")
                if a.shape != b.shape
                else f"first at step {int(np.argmax(np.any((a != b).reshape(len(a), -1), axis=1)))}"
            )
            raise ConfigurationError(
                f"{what_env} is not deterministic: two replays of one random control sequence from "
                f"reset(seed={seed}) gave different {what} ({where}). GymnasiumDomain replays every trajectory "
                "from (seed, controls): draw all randomness from self.np_random, which reset(seed=...) seeds"
            )


def check_phi(phi: Any, dim: int | None, where: str) -> np.ndarray:
    """The feature function's output as a finite float vector (d,), or a clear error."""
    try:
        out = np.asarray(phi, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"the feature function returned {type(phi).__name__}, not numbers ({where})") from None
    if out.ndim != 1 or out.size < 1:
        raise ShapeError(f"the feature function must return a vector (d,), got shape {out.shape} ({where})")
    if dim is not None and out.shape != (dim,):
        raise ShapeError(f"the feature function returned shape {out.shape}, earlier ({dim},) ({where})")
    if not np.all(np.isfinite(out)):
        raise ConfigurationError(f"the feature function returned non-finite values {out} ({where})")
    return out


def default_horizon(env) -> int:
    limit = getattr(getattr(env, "spec", None), "max_episode_steps", None)
    if limit is None:
        raise ConfigurationError(f"{env} has no max_episode_steps in its spec: give the gymnasium option horizon")
    return int(limit)


def default_segments(horizon: int) -> int:
    """``ceil(horizon / 25)`` segments, between 1 and 10 (Pendulum-v1: 8 of 25 steps; 1000 steps: 10)."""
    return int(min(10, max(1, math.ceil(horizon / 25))))
