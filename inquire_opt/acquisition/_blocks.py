"""Small helpers shared by the blocked kernels of every precision."""

from __future__ import annotations

import numpy as np

__all__ = ["xlogx", "scatter_triu"]


def xlogx(s: np.ndarray) -> np.ndarray:
    """``s * log(s)`` in float64 with the limit 0 at s = 0, without warnings."""
    s = np.asarray(s, dtype=float)
    out = np.zeros_like(s)
    np.log(s, out=out, where=s > 0)
    out *= s
    return out


def scatter_triu(out: np.ndarray, n: int, i0: int, block: np.ndarray) -> None:
    """Write rows i0.. of the pair gains (block[r, c] is pair (i0 + r, i0 + 1 + c)) into
    ``out`` in ``numpy.triu_indices(n, 1)`` order, keeping only pairs j > i."""
    for r in range(block.shape[0]):
        i = i0 + r
        start = i * (2 * n - i - 1) // 2
        out[start : start + n - 1 - i] = block[r, r:]
