"""Gains and volume removal of weak-preference queries (Davidson's tie model), row by row.

A pair's three probabilities depend only on ``u = (R_i - R_j) / 2``: with ``a = |u|`` and
``t = e^-a``, ``D = 1 + t^2 + nu t``, the more likely of the two answers has probability
``1 / D``, the other ``t^2 / D`` and the tie ``nu t / D`` (see
:func:`~inquire_opt.core.interactions.weak_preference.davidson_log_probabilities`), so each
entry costs one ``exp`` and one ``log1p``.  Row i of the triangle, every pair (i, j > i), is
one (N - i - 1, M) computation: N^2 M / 2 entries in all, with memory N M.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from inquire_opt.acquisition.information_gain import GainWorkspace

if TYPE_CHECKING:
    from inquire_opt.core.interactions.weak_preference import WeakPreference

#: the first, second and tie probabilities and sum_c P log P of a block of pairs
Probabilities = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

__all__ = ["weak_preference_kernel", "weak_preference_volume_kernel"]


def _probabilities(u: np.ndarray, nu: float) -> Probabilities:
    """(P(first), P(second), P(tie), sum_c P log P) of every entry of ``u``."""
    a = np.abs(u)
    t = np.exp(-a)
    t2 = t * t
    inv = 1.0 / (1.0 + t2 + nu * t)
    log_d = np.log1p(t2 + nu * t)
    hi, lo, tie = inv, t2 * inv, nu * t * inv
    first = np.where(u >= 0, hi, lo)
    plogp = -log_d - a * (2.0 * lo + tie) + tie * math.log(nu)
    return first, hi + lo - first, tie, plogp


def _rows(r: np.ndarray, nu: float, score: Callable[..., np.ndarray]) -> np.ndarray:
    n, m = r.shape
    out = np.empty(n * (n - 1) // 2)
    start = 0
    for i in range(n - 1):
        out[start : start + n - i - 1] = score(*_probabilities(0.5 * (r[i] - r[i + 1 :]), nu), m)
        start += n - i - 1
    return out


def _xlogx(s: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        out: np.ndarray = np.where(s > 0, s * np.log(s), 0.0)
        return out


def _gain(first: np.ndarray, second: np.ndarray, tie: np.ndarray, plogp: np.ndarray, m: int) -> np.ndarray:
    s_log_s = sum(_xlogx(p.sum(axis=1)) for p in (first, second, tie))
    gain: np.ndarray = math.log(m) + (plogp.sum(axis=1) - s_log_s) / m
    return gain


def _volume(first: np.ndarray, second: np.ndarray, tie: np.ndarray, plogp: np.ndarray, m: int) -> np.ndarray:
    return cast(np.ndarray, 1.0 - sum(p.mean(axis=1) ** 2 for p in (first, second, tie)))


def weak_preference_kernel(
    interaction: WeakPreference, r: np.ndarray, workspace: GainWorkspace | None = None
) -> np.ndarray:
    """Expected information gain (Eq. 9 / M) of every pair i < j in triu order."""
    interaction.check_samples(r.shape[0])
    return _rows(r, interaction.tie, _gain)


def weak_preference_volume_kernel(
    interaction: WeakPreference, r: np.ndarray, workspace: GainWorkspace | None = None, **_: Any
) -> np.ndarray:
    """Expected volume removed, ``1 - sum_c Pbar(c)^2``, of every pair i < j in triu order."""
    interaction.check_samples(r.shape[0])
    return _rows(r, interaction.tie, _volume)
