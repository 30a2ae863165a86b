"""One Lunar Lander episode on gymnasium's own environment, and what any episode of
:class:`~inquire_opt.domains.lander.LunarLanderDomain` becomes: features, checked.

- :func:`make_env`: gymnasium's continuous ``LunarLander`` (imported quietly: Box2D's bindings
  warn while importing);
- :func:`step_episode`: the reference simulator, gymnasium's environment stepped frame by frame
  with the controls held piecewise constant, to the episode's end and its outcome;
- :func:`episode_features`: phi (4,) from an episode's observations, the last held to the
  horizon (the formula is in :mod:`inquire_opt.domains.lander`'s docstring);
- :func:`checked_features`: the observations of either simulator checked finite and bounded,
  with their features.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from inquire_opt.errors import SolverError

__all__ = ["make_env", "step_episode", "episode_features", "checked_features"]

_BLOWUP = 1e3  # |observation| beyond this is an unstable simulation


def make_env(render_mode: str | None = None) -> Any:
    """gymnasium's ``LunarLander(continuous=True)``, rendering in ``render_mode`` (None: not at all)."""
    # Box2D's SWIG bindings emit DeprecationWarnings while importing (and, under
    # warnings-as-errors, crash the interpreter); pygame may warn on import too
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from gymnasium.envs.box2d.lunar_lander import LunarLander

        if render_mode is not None:
            import pygame  # noqa: F401  (imported here, under the filter, before render() does)
    return LunarLander(render_mode=render_mode, continuous=True)


def step_episode(
    env: Any, seed: int, controls: np.ndarray, max_frames: int, frames_per_segment: int, frames: list | None = None
) -> tuple[list, str]:
    """(observations from ``env.reset(seed=seed)`` on, outcome) of one episode of at most ``max_frames``
    frames, control segment s (row s of ``controls`` (S, 2)) held for ``frames_per_segment`` frames.

    ``outcome`` is "crashed", "left" (off screen), "rested" (landed and asleep) or "timeout".
    ``frames`` collects ``env.render()`` after the reset and every step."""
    obs0, _ = env.reset(seed=seed)
    out = [obs0]
    if frames is not None:
        frames.append(env.render())
    actions = controls.astype(np.float32)
    for f in range(max_frames):
        obs, _, terminated, _, _ = env.step(actions[f // frames_per_segment])
        out.append(obs)
        if frames is not None:
            frames.append(env.render())
        if terminated:
            un = env.unwrapped
            return out, "crashed" if un.game_over else "left" if abs(obs[0]) >= 1.0 else "rested"
    return out, "timeout"


def episode_features(obs: np.ndarray, horizon: int) -> np.ndarray:
    """phi (4,) from observations (L, 8) of one episode, the last one held to ``horizon``
    frames (see :mod:`inquire_opt.domains.lander`)."""
    pos, vel, ang = obs[:, 0:2], obs[:, 2:4], obs[:, 4]
    held = horizon - len(obs)  # frames after the episode ended hold its last observation

    def mean(x):
        return (np.sum(x) + held * x[-1]) / horizon

    return np.exp(
        -np.array(
            [
                mean(np.abs(ang)),
                mean(np.linalg.norm(vel, axis=1)),
                mean(np.linalg.norm(pos, axis=1)),
                float(np.linalg.norm(pos[-1])),
            ]
        )
    )


def checked_features(out: Any, seed: int, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """(phi (4,), observations (L + 1, 8) as floats) of an episode's observations ``out``, the reset's
    first; an observation that is not finite or beyond 1e3 is a :class:`SolverError`."""
    obs = np.asarray(out, dtype=float)
    if not np.all(np.isfinite(obs)) or np.max(np.abs(obs)) > _BLOWUP:
        raise SolverError(f"lander simulation is unstable (non-finite or |obs| > {_BLOWUP:g}) at state {seed}")
    return episode_features(obs[1:], horizon), obs
