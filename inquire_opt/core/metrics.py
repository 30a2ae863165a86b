"""The two per-query metrics of Algorithm 3.

- distance: ``arccos(w_hat . w*) / pi`` in [0, 1];
- performance: per test state ``(phi(t).w* - phi(t_min).w*) / (phi(t_max).w* - phi(t_min).w*)``
  with t the optimal trajectory under ``w_hat``; values above 1 mean the optimiser
  found a better trajectory under ``w_hat`` than under ``w*`` (a local optimum) and
  are kept, and counted, not clipped.

Curves and areas under them are the reporting layer's (:mod:`inquire_opt.reporting.curves`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["distance", "performance"]


def distance(w_hat: ArrayLike, w_star: ArrayLike) -> float:
    """Angle between the two (normalised) vectors, as a fraction of pi."""
    a = np.asarray(w_hat, dtype=float)
    b = np.asarray(w_star, dtype=float)
    cos = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.acos(min(1.0, max(-1.0, cos))) / math.pi


def performance(reward: ArrayLike, reward_min: ArrayLike, reward_max: ArrayLike) -> NDArray[np.float64]:
    """Scaled task reward per test state (see module docstring)."""
    r, r_min, r_max = (np.asarray(x, dtype=float) for x in (reward, reward_min, reward_max))
    span = r_max - r_min
    if np.any(span <= 0):
        raise ValueError(f"optimal and least-optimal rewards coincide or are reversed: {span=}")
    scaled: NDArray[np.float64] = (r - r_min) / span
    return scaled
