"""Gains and volume removal of weak-preference queries (Davidson's tie model), row by row.

A pair's three probabilities depend only on ``u = (R_i - R_j) / 2`` (see
:func:`~inquire_opt.core.interactions.weak_preference.davidson_log_probabilities`), so
row i of the triangle, every pair (i, j > i), is one (N - i - 1, M) computation into
buffers of the workspace: N^2 M / 2 entries in all, with memory N M.
"""

from __future__ import annotations

import math

import numpy as np

from inquire_opt.acquisition.information_gain import GainWorkspace
from inquire_opt.core.interactions.weak_preference import davidson_log_probabilities

__all__ = ["weak_preference_kernel", "weak_preference_volume_kernel"]


def _rows(r: np.ndarray, log_nu: float, score) -> np.ndarray:
    n, m = r.shape
    out = np.empty(n * (n - 1) // 2)
    start = 0
    for i in range(n - 1):
        log_p = davidson_log_probabilities(0.5 * (r[i] - r[i + 1:]), log_nu)  # (n-i-1, M, 3)
        out[start:start + n - i - 1] = score(log_p, m)
        start += n - i - 1
    return out


def _gain(log_p: np.ndarray, m: int) -> np.ndarray:
    p = np.exp(log_p)
    s = p.sum(axis=1)  # (rows, 3): sum over the M samples
    with np.errstate(divide="ignore", invalid="ignore"):
        s_log_s = np.where(s > 0, s * np.log(s), 0.0).sum(axis=1)
    return math.log(m) + ((p * log_p).sum(axis=(1, 2)) - s_log_s) / m


def _volume(log_p: np.ndarray, m: int) -> np.ndarray:
    mean = np.exp(log_p).mean(axis=1)
    return 1.0 - (mean * mean).sum(axis=1)


def weak_preference_kernel(interaction, r: np.ndarray, workspace: GainWorkspace | None = None) -> np.ndarray:
    """Expected information gain (Eq. 9 / M) of every pair i < j in triu order."""
    interaction.check_samples(r.shape[0])
    return _rows(r, math.log(interaction.tie), _gain)


def weak_preference_volume_kernel(interaction, r: np.ndarray, workspace: GainWorkspace | None = None,
                                  **_: object) -> np.ndarray:
    """Expected volume removed, ``1 - sum_c Pbar(c)^2``, of every pair i < j in triu order."""
    interaction.check_samples(r.shape[0])
    return _rows(r, math.log(interaction.tie), _volume)
