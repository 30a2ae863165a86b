"""The learner's response model (Eqs. 2-8): choice log probabilities from the reward matrix.

With ``T`` the N sampled trajectories and ``Omega`` the M weight samples, the
reward matrix is ``R = beta * Phi @ Omega.T`` (N, M); the paper's ``E`` of
Eq. 4 is ``exp(R)`` and is never built.  The functions here give each built-in
interaction type's *dense* log probabilities ``log P(c | q, w)`` as (Q, C, M)
arrays: the definition that the interaction types expose, that tests compare
against, and that the acquisition layer's blocked kernels reproduce fast.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inquire_opt._arrays import as_features
from inquire_opt._validate import finite_number, real_array, real_scalar
from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = [
    "reward_matrix",
    "demonstration_log_probabilities",
    "preference_log_probabilities",
    "correction_log_probabilities",
    "binary_log_probabilities",
]


def reward_matrix(phi: ArrayLike, omega: ArrayLike, beta: float) -> NDArray[np.float64]:
    """``R = beta * Phi @ Omega.T`` (N, M), after validating shapes and values.

    ``R`` must be finite, and so must its spread ``max - min`` per weight sample (the
    gain kernels take differences of rewards): a beta or feature scale that
    overflows the float range is a :class:`ConfigurationError` naming both."""
    phi = as_features(real_array("phi", phi), name="phi")
    omega = as_features(real_array("omega", omega), name="omega")
    if phi.shape[1] != omega.shape[1]:
        raise ShapeError(f"feature dimension of phi and omega disagree: {phi.shape=} (N, d) vs {omega.shape=} (M, d)")
    if omega.shape[0] < 1:
        raise ConfigurationError(f"need M >= 1 weight samples, got {omega.shape=}")
    if phi.shape[0] < 1:
        raise ConfigurationError(f"need N >= 1 trajectories, got {phi.shape=}")
    beta = finite_number("beta", real_scalar("beta", beta), minimum=0.0)
    with np.errstate(over="ignore", invalid="ignore"):
        r: NDArray[np.float64] = beta * (phi @ omega.T)
        spread = r.max(axis=0) - r.min(axis=0)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(spread))):
        scale = float(np.max(np.abs(phi))) if phi.size else 0.0
        with np.errstate(over="ignore"):
            product = beta * scale
        raise ConfigurationError(
            f"the rewards R = beta * phi . w overflow the float range: beta = {beta:g} times features up to "
            f"|phi| = {scale:g} (beta * |phi| = {product:g}; rewards and their differences must stay below "
            f"~{np.finfo(float).max / 2:.1e}); lower beta or rescale the features"
        )
    return r


def demonstration_log_probabilities(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """``log P(c | w) = R[c, w] - logsumexp_t R[t, w]`` as (1, N, M) (Eq. 5/51)."""
    top = r.max(axis=0, keepdims=True)
    lse = top + np.log(np.exp(r - top).sum(axis=0, keepdims=True))
    out: NDArray[np.float64] = (r - lse)[None]
    return out


def binary_log_probabilities(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Binary log probabilities (N, 2, M), choice 0 = negative, 1 = positive (Eq. 8/63-65).

    ``P(+ | q, w) = e(q) / (e(q) + mean_{j != q} e(j))`` with ``e = exp(R)``; the
    log of ``sum_{j != q} e(j)`` is taken without cancellation: for every q that
    is not the column maximum, ``e(q) <= sum/2`` so ``log1p(-e(q)/sum)`` is exact;
    for the maximum it is recomputed over the other rows directly.
    """
    n, m = r.shape
    if n < 2:
        raise ConfigurationError(f"binary feedback needs N >= 2 trajectories, got N={n}")
    top_idx = np.argmax(r, axis=0)
    top = r[top_idx, np.arange(m)]
    shifted = np.exp(r - top)
    total = shifted.sum(axis=0)
    lse_all = top + np.log(total)
    ratio = shifted / total
    ratio[top_idx, np.arange(m)] = 0.0  # handled exactly below
    lse_others = lse_all + np.log1p(-ratio)
    # exact lse over j != argmax for the maximal row of every column
    masked = r.copy()
    masked[top_idx, np.arange(m)] = -np.inf
    second = masked.max(axis=0)
    with np.errstate(under="ignore"):
        rest = second + np.log(np.exp(masked - second).sum(axis=0))
    lse_others[top_idx, np.arange(m)] = rest
    log_mean_others = lse_others - math.log(n - 1)
    denom = np.logaddexp(r, log_mean_others)
    out = np.empty((n, 2, m))
    out[:, 1, :] = r - denom
    out[:, 0, :] = log_mean_others - denom
    return out


def correction_log_probabilities(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Dense (N, N, M) correction log probabilities, for small N (tests, inspection)."""
    d = r[:, None, :] - r[None, :, :]  # R_q - R_c
    s = -np.logaddexp(0.0, d)
    top = s.max(axis=1, keepdims=True)
    lse = top + np.log(np.exp(s - top).sum(axis=1, keepdims=True))
    out: NDArray[np.float64] = s - lse
    return out


def preference_log_probabilities(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Dense (N(N-1)/2, 2, M) preference log probabilities in triu order; choice 0 = i, 1 = j."""
    i, j = np.triu_indices(r.shape[0], 1)
    denom = np.logaddexp(r[i], r[j])
    return np.stack([r[i] - denom, r[j] - denom], axis=1)
