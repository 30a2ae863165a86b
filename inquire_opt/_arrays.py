"""Array helpers shared by every layer (a leaf: imports nothing of ours but the errors)."""

from __future__ import annotations

from typing import Any

import numpy as np

from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = ["as_features", "unit_rows", "frozen", "same_array"]


def frozen(array: Any, *, dtype=float) -> np.ndarray:
    """A read-only copy of ``array``."""
    out = np.array(array, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def as_features(phi: Any, *, name: str = "phi", ndim: int = 2) -> np.ndarray:
    """Return ``phi`` as a finite float array of ``ndim`` dimensions, or raise a clear error."""
    arr = np.asarray(phi, dtype=float)
    if arr.ndim != ndim:
        raise ShapeError(f"{name} must have {ndim} dimension(s), got {arr.shape=}")
    if arr.size and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))
        raise ConfigurationError(
            f"{name} contains {len(bad)} non-finite value(s) (NaN or infinite), first at index {tuple(bad[0])}"
        )
    return arr


def unit_rows(x: np.ndarray) -> np.ndarray:
    """Rows of ``x`` scaled to unit Euclidean norm (zero rows raise)."""
    norms = np.linalg.norm(x, axis=-1, keepdims=True)
    if np.any(norms == 0):
        raise ConfigurationError("cannot normalise a zero weight vector")
    return x / norms


def same_array(a: Any, b: Any) -> bool:
    """Whether ``a`` and ``b`` are equal float arrays (False for anything numpy cannot compare)."""
    try:
        return bool(np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float)))
    except (TypeError, ValueError):
        return False
