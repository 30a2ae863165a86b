"""The feedback log-likelihood (Eq. 11-13, Table 1) and its gradient, vectorised.

For feedback items F with accepted and rejected feature sets ``c+`` and ``c-``

    l(w) = sum_F [ logsumexp_{t in c+} beta phi(t).w  -  logsumexp_{t in c+ u c-} beta phi(t).w ]

    grad l(w) = beta sum_F [ softmax_{c+}-weighted mean of phi  -  softmax_{c+ u c-}-weighted mean of phi ]

(Eq. 12; Eq. 13 is the special case |c+| = 1).  All items are packed once into
one row matrix, c+ rows then c- rows per item, so evaluating l and its gradient
at S weight vectors is one matrix product and a few segment reductions, with no
Python loop over items or trajectories.  Each segment uses its own maximum, so
no ``exp`` can overflow and no ``log`` sees 0, whatever beta and the features.

Rows may carry log-weights ``log a_t`` (``offsets``): every ``beta phi(t).w`` above
becomes ``beta phi(t).w + log a_t``, so a set can enter as a weighted sum of its
``exp`` (binary feedback's mean over T, Eq. 8/63).  Without them all weights are 1.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inquire_opt.core.types import Feedback, as_features
from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = ["FeedbackSet"]


@dataclass(frozen=True, eq=False)
class FeedbackSet:
    """Packed feedback for likelihood evaluation.

    ``rows`` (R, d) holds every item's c+ rows followed by its c- rows;
    ``bounds`` (2K + 1,) are the segment boundaries ``[s_0, s_0 + |c+_0|, s_1, ...]``
    with ``s_{k+1}`` the start of item k + 1; ``offsets`` (R,) the rows' log-weights
    or None (all 0).
    """

    rows: NDArray[np.float64]
    bounds: NDArray[np.intp]
    beta: float
    interactions: tuple[str, ...] = ()
    offsets: NDArray[np.float64] | None = None
    _sizes: NDArray[np.intp] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not np.isfinite(self.beta) or self.beta < 0:
            raise ConfigurationError(f"beta must be finite and >= 0, got {self.beta}")
        if self.offsets is not None and np.shape(self.offsets) != (int(self.bounds[-1]),):
            raise ShapeError(
                f"offsets must have one log-weight per row ({int(self.bounds[-1])}), got {np.shape(self.offsets)}"
            )
        object.__setattr__(self, "_sizes", np.diff(self.bounds))

    @classmethod
    def from_feedback(cls, feedback: Sequence[Feedback], beta: float) -> FeedbackSet:
        return cls.from_sets(
            [(f.c_plus, f.c_minus, f.log_weights) for f in feedback], beta, tuple(f.interaction for f in feedback)
        )

    @classmethod
    def from_sets(cls, sets: Iterable[Sequence[Any]], beta: float, interactions: tuple[str, ...] = ()) -> FeedbackSet:
        """From a sequence of ``(c_plus, c_minus)`` feature arrays, or of
        ``(c_plus, c_minus, log_weights)`` with ``log_weights`` None or a pair of arrays."""
        blocks: list[NDArray[np.float64]] = []
        bounds: list[int] = []
        offsets: list[NDArray[np.float64]] = []
        start, dim = 0, None
        for k, item in enumerate(sets):
            plus, minus = item[0], item[1]
            weights = item[2] if len(item) > 2 else None
            plus = as_features(plus, name=f"c_plus[{k}]")
            minus = as_features(minus, name=f"c_minus[{k}]")
            if len(plus) == 0 or len(minus) == 0:
                raise ShapeError(f"feedback item {k} needs non-empty c+ and c-: {plus.shape=} {minus.shape=}")
            dim = plus.shape[1] if dim is None else dim
            if plus.shape[1] != dim or minus.shape[1] != dim:
                raise ShapeError(f"feedback item {k} has dimension {plus.shape[1]}/{minus.shape[1]}, expected {dim}")
            blocks += [plus, minus]
            bounds += [start, start + len(plus)]
            start += len(plus) + len(minus)
            if weights is None:
                offsets.append(np.zeros(len(plus) + len(minus)))
            else:
                wp, wm = (np.asarray(x, dtype=float).ravel() for x in weights)
                if len(wp) != len(plus) or len(wm) != len(minus):
                    raise ShapeError(
                        f"feedback item {k}: log-weights {len(wp)}/{len(wm)} for {len(plus)}/{len(minus)} rows"
                    )
                offsets.append(np.concatenate([wp, wm]))
        bounds.append(start)
        rows = np.concatenate(blocks) if blocks else np.zeros((0, 0))
        weighted = any(np.any(o) for o in offsets)
        return cls(
            rows=rows,
            bounds=np.asarray(bounds, dtype=np.intp),
            beta=float(beta),
            interactions=interactions,
            offsets=np.concatenate(offsets) if weighted else None,
        )

    @property
    def size(self) -> int:
        """Number of feedback items K."""
        return (len(self.bounds) - 1) // 2

    @property
    def plus_sizes(self) -> NDArray[np.intp]:
        """|c+| of every item, (K,)."""
        return self._sizes[0::2]

    @property
    def minus_sizes(self) -> NDArray[np.intp]:
        """|c-| of every item, (K,)."""
        return self._sizes[1::2]

    def item(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Item k's ``(c+, c-)`` feature arrays."""
        a, b, c = self.bounds[2 * k : 2 * k + 3]
        return self.rows[a:b], self.rows[b:c]

    @property
    def row_offsets(self) -> NDArray[np.float64]:
        """The rows' log-weights (R,), zeros when there are none."""
        return np.zeros(int(self.bounds[-1])) if self.offsets is None else self.offsets

    @property
    def dim(self) -> int:
        return int(self.rows.shape[1]) if self.size else 0

    def _check(self, w: ArrayLike) -> NDArray[np.float64]:
        w = np.asarray(w, dtype=float)
        if w.ndim != 2:
            raise ShapeError(f"weights must be (S, d), got {w.shape=}")
        if self.size and w.shape[1] != self.dim:
            raise ShapeError(f"weights have dimension {w.shape[1]} but the feedback has {self.dim}: {w.shape=}")
        return w

    def _segments(
        self, w: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Per-row ``exp(z - segment max)`` (S, R), the segment maxima (S, 2K) and the
        log-sum-exp of c+ and of c- per item (S, K).  Rows run along the last,
        contiguous axis, where ``reduceat`` is several times faster."""
        z = self.beta * (w @ self.rows.T)
        if self.offsets is not None:
            z += self.offsets
        starts = self.bounds[:-1]
        top = np.maximum.reduceat(z, starts, axis=1)  # c+ and c- maxima alternate
        z -= np.repeat(top, self._sizes, axis=1)
        np.exp(z, out=z)
        lse = top + np.log(np.add.reduceat(z, starts, axis=1))
        return z, top, lse[:, 0::2], lse[:, 1::2]

    def log_likelihood(self, w: ArrayLike) -> NDArray[np.float64]:
        """l(w) for each row of ``w`` (S, d) -> (S,).  Zero when there is no feedback."""
        w = self._check(w)
        if self.size == 0:
            return np.zeros(w.shape[0])
        _, _, lse_plus, lse_minus = self._segments(w)
        ll: NDArray[np.float64] = (lse_plus - np.logaddexp(lse_plus, lse_minus)).sum(axis=1)
        return ll

    def log_likelihood_and_gradient(self, w: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """l(w) (S,) and its Euclidean gradient (S, d) (Eq. 12).

        A row t of item k in segment s (its c+ or its c-) has softmax weight
        ``e_t * exp(top_s - lse)`` with ``e_t = exp(z_t - top_s)``, so the
        gradient's row coefficients are ``e_t`` times one factor per segment:
        ``exp(top_s - lse+_k) - exp(top_s - lse_k)`` on c+ and
        ``-exp(top_s - lse_k)`` on c-, with ``lse_k`` over c+ u c-.
        """
        w = self._check(w)
        if self.size == 0:
            return np.zeros(w.shape[0]), np.zeros_like(w)
        e, top, lse_plus, lse_minus = self._segments(w)
        lse_all = np.logaddexp(lse_plus, lse_minus)
        factor = np.empty_like(top)
        factor[:, 1::2] = -np.exp(top[:, 1::2] - lse_all)
        factor[:, 0::2] = np.exp(top[:, 0::2] - lse_plus) - np.exp(top[:, 0::2] - lse_all)
        e *= np.repeat(factor, self._sizes, axis=1)
        grad = self.beta * (e @ self.rows)
        return (lse_plus - lse_all).sum(axis=1), grad

    def extend(self, other: FeedbackSet) -> FeedbackSet:
        """Items of ``self`` followed by those of ``other`` (same beta)."""
        if other.beta != self.beta:
            raise ConfigurationError(f"cannot join feedback with beta {self.beta} and {other.beta}")
        if self.size == 0:
            return other
        if other.size == 0:
            return self
        if other.dim != self.dim:
            raise ShapeError(f"cannot join feedback of dimension {self.dim} and {other.dim}")
        bounds = np.concatenate([self.bounds[:-1], other.bounds + self.bounds[-1]])
        weighted = self.offsets is not None or other.offsets is not None
        return FeedbackSet(
            rows=np.concatenate([self.rows, other.rows]),
            bounds=bounds,
            beta=self.beta,
            interactions=self.interactions + other.interactions,
            offsets=np.concatenate([self.row_offsets, other.row_offsets]) if weighted else None,
        )
