"""Expected information gain (Eq. 2 / Eq. 9), computed in log space.

For one query with choice probabilities ``P[c, m] = P(c | w_m)`` over M weight
samples, Eq. 9 summed over choices and samples and divided by M is

    gain = (1/M) sum_c sum_m P[c,m] log(M P[c,m] / S_c),   S_c = sum_m P[c,m]
         = log M + (1/M) [ sum_{c,m} P log P  -  sum_c S_c log S_c ],

using ``sum_c S_c = M`` (each column of P is a distribution).  This is the
mutual information (in nats) between the teacher's choice and ``w`` under a
uniform prior on the samples: ``0 <= gain <= min(log M, log |C|)``.  The 1/M
factor does not change any argmax, including Eq. 10's.

The reward matrix is ``R = beta * Phi @ Omega.T`` (N, M); nothing is ever
exponentiated outside log space.  Preference and correction gains touch
N^2 M entries: they are computed in blocks of query rows into buffers of a
:class:`GainWorkspace` that are allocated once and reused, using the
identities (with ``D = R_a - R_b``, ``softplus(D) = log(1 + e^D)``)

    log(e^{R_b} / (e^{R_a} + e^{R_b})) = -softplus(D),
    e^{R_b} / (e^{R_a} + e^{R_b})      = sigmoid(-D),

evaluated stably from ``a = exp(-|D|)`` alone, so each tensor entry costs
one ``exp`` and one ``log1p``.
"""

from __future__ import annotations

import math

import numpy as np

from inquire_opt.core.response import (
    binary_log_probabilities,
    demonstration_log_probabilities,
    reward_matrix,
)
from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = [
    "gains",
    "GAIN_KERNELS",
    "GainWorkspace",
    "reward_matrix",
    "gain_from_log_probabilities",
    "demonstration_gain",
    "preference_gains",
    "correction_gains",
    "binary_log_probabilities",
    "binary_gains",
    "xlogx",
    "KERNELS",
    "FACTORED_RANGE",
]

#: bytes per block buffer (about one L2 cache); the kernels use 2 (factored) to 6 (stable) of them.
DEFAULT_BLOCK_BYTES = 4 * 2**20


class GainWorkspace:
    """Reusable scratch buffers for the blocked gain kernels.

    ``get(name, shape, dtype)`` returns a view of a buffer that is allocated on
    first use and only re-allocated when a larger one is needed, so repeated
    queries at the same (N, M) allocate nothing (and pay no first-touch page
    faults).  ``block_bytes`` bounds the size of each buffer and so the memory
    of query generation.
    """

    def __init__(self, block_bytes: int = DEFAULT_BLOCK_BYTES) -> None:
        if block_bytes < 8:
            raise ConfigurationError(f"block_bytes must be >= 8, got {block_bytes}")
        self.block_bytes = int(block_bytes)
        self._buffers: dict[str, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        dtype = np.dtype(dtype)
        size = int(np.prod(shape))
        buf = self._buffers.get(name)
        if buf is None or buf.dtype != dtype or buf.size < size:
            buf = np.empty(size, dtype=dtype)
            self._buffers[name] = buf
        return buf[:size].reshape(shape)

    def rows_per_block(self, row_entries: int) -> int:
        """How many query rows of ``row_entries`` float64 values fit in one buffer."""
        return max(1, self.block_bytes // (8 * max(1, row_entries)))

    @property
    def nbytes(self) -> int:
        return sum(b.nbytes for b in self._buffers.values())




def xlogx(s: np.ndarray) -> np.ndarray:
    """``s * log(s)`` with the limit 0 at s = 0, without warnings."""
    s = np.asarray(s, dtype=float)
    out = np.zeros_like(s)
    np.log(s, out=out, where=s > 0)
    out *= s
    return out


def gain_from_log_probabilities(log_p: np.ndarray) -> np.ndarray:
    """Gains (Q,) from log choice probabilities ``log_p`` (Q, C, M), all finite."""
    log_p = np.asarray(log_p, dtype=float)
    if log_p.ndim != 3:
        raise ShapeError(f"log probabilities must be (Q, C, M), got {log_p.shape=}")
    m = log_p.shape[2]
    p = np.exp(log_p)
    s = p.sum(axis=2)
    plogp = np.einsum("qcm,qcm->q", p, log_p)
    return math.log(m) + (plogp - xlogx(s).sum(axis=1)) / m




def demonstration_gain(r: np.ndarray) -> np.ndarray:
    """Gain of the single demonstration query, shape (1,)."""
    return gain_from_log_probabilities(demonstration_log_probabilities(r))




def binary_gains(r: np.ndarray) -> np.ndarray:
    """Gain of every binary query q in T, shape (N,)."""
    return gain_from_log_probabilities(binary_log_probabilities(r))


def _sigmoid_softplus(d, a, sp, inv, mask, tmp):
    """Fill, for the difference block ``d``: ``a = exp(-|d|)``, ``sp = softplus(d)``,
    ``inv = 1/(1+a)`` and ``mask = d > 0``; ``tmp`` is scratch."""
    np.abs(d, out=a)
    np.negative(a, out=a)
    np.exp(a, out=a)
    np.log1p(a, out=sp)
    np.maximum(d, 0.0, out=tmp)
    sp += tmp
    np.add(a, 1.0, out=inv)
    np.reciprocal(inv, out=inv)
    np.greater(d, 0.0, out=mask)


def _correction_gains_stable(r: np.ndarray, ws: GainWorkspace) -> np.ndarray:
    """Correction gains from differences ``D = R_q - R_c``: valid for any range of R."""
    n, m = r.shape
    b = min(n, ws.rows_per_block(n * m))
    shape = (b, n, m)
    d, a, sp, inv, sig = (ws.get(k, shape) for k in ("d", "a", "sp", "inv", "sig"))
    mask = ws.get("mask", shape, dtype=bool)
    gains = np.empty(n)
    log_m = math.log(m)
    for q0 in range(0, n, b):
        q1 = min(n, q0 + b)
        k = q1 - q0
        dv, av, spv, invv, sigv, maskv = (x[:k] for x in (d, a, sp, inv, sig, mask))
        np.subtract(r[q0:q1, None, :], r[None, :, :], out=dv)  # D = R_q - R_c
        _sigmoid_softplus(dv, av, spv, invv, maskv, sigv)
        np.multiply(av, invv, out=sigv)  # sigmoid(-D) = a / (1 + a) where D > 0 ...
        np.logical_not(maskv, out=maskv)
        np.copyto(sigv, invv, where=maskv)  # ... and 1 / (1 + a) where D <= 0
        z = sigv.sum(axis=1)  # (k, M), >= 1/2 thanks to c = q
        np.multiply(sigv, spv, out=spv)
        w = spv.sum(axis=1)  # sum_c sigma * softplus
        # sum_c P log P = sum_c (sigma/Z)(-softplus - log Z) = -W/Z - log Z
        plogp = (-(w / z) - np.log(z)).sum(axis=1)
        s = np.matmul(sigv, (1.0 / z)[:, :, None])[:, :, 0]  # S_c = sum_m P[c, m]
        gains[q0:q1] = log_m + (plogp - xlogx(s).sum(axis=1)) / m
    return gains




def _preference_gains_stable(r: np.ndarray, ws: GainWorkspace) -> np.ndarray:
    """Preference gains from differences ``D = R_j - R_i``: valid for any range of R."""
    n, m = r.shape
    b = min(n, ws.rows_per_block(n * m))
    out = np.empty(n * (n - 1) // 2)
    log_m = math.log(m)
    for i0 in range(0, n - 1, b):
        i1 = min(n - 1, i0 + b)
        k, cols = i1 - i0, n - i0 - 1  # columns j in (i0, n); contiguous views of the buffers
        dv, av, spv, invv, sigv = (ws.get(name, (k, cols, m)) for name in ("d", "a", "sp", "inv", "sig"))
        maskv = ws.get("mask", (k, cols, m), dtype=bool)
        np.subtract(r[None, i0 + 1 :, :], r[i0:i1, None, :], out=dv)  # D = R_j - R_i
        _sigmoid_softplus(dv, av, spv, invv, maskv, sigv)
        # sum_c P log P = log P_i + P_j * D = -softplus(D) + sigmoid(D) * D
        np.multiply(av, invv, out=av)  # a / (1 + a)
        np.copyto(sigv, av)
        np.copyto(sigv, invv, where=maskv)  # sigmoid(D) = P(j | w)
        s_j = sigv.sum(axis=2)
        np.logical_not(maskv, out=maskv)
        np.copyto(av, invv, where=maskv)  # sigmoid(-D) = P(i | w)
        s_i = av.sum(axis=2)
        np.multiply(sigv, dv, out=sigv)
        sigv -= spv
        plogp = sigv.sum(axis=2)
        _scatter_triu(out, n, i0, log_m + (plogp - xlogx(s_i) - xlogx(s_j)) / m)
    return out




#: largest per-column spread of R (max - min) for which the factored kernels are used:
#: ``u = exp(R - max)`` then stays a normal double (e^-600 ~ 3e-261), so no ratio of u's
#: loses precision; beyond it the difference-based kernels are exact for any range
FACTORED_RANGE = 600.0
KERNELS = ("auto", "factored", "stable")


def _factor(r: np.ndarray):
    """``u = exp(R - max_t R)`` (N, M) and ``log u``, or None when R's spread is too wide."""
    spread = float(np.max(r.max(axis=0) - r.min(axis=0)))
    if spread > FACTORED_RANGE:
        return None
    log_u = r - r.max(axis=0, keepdims=True)
    return np.exp(log_u), log_u


def _pick(r: np.ndarray, kernel: str):
    if kernel not in KERNELS:
        raise ConfigurationError(f"unknown gain kernel {kernel!r}; known: {', '.join(KERNELS)}")
    factored = _factor(r) if kernel != "stable" else None
    if kernel == "factored" and factored is None:
        raise ConfigurationError(
            f"the factored kernel needs a reward spread <= {FACTORED_RANGE} per weight sample; use 'stable' or 'auto'"
        )
    return factored


def _correction_gains_factored(u: np.ndarray, log_u: np.ndarray, ws: GainWorkspace) -> np.ndarray:
    """Correction gains with ``e^{R_c - R_q} = u_c / u_q``: per entry one add, one log,
    one division and three fused multiply-sums (einsum), no exp.

    With ``s = u_c + u_q``: ``sigma = u_c / s``, ``log sigma = log u_c - log s``,
    ``Z = sum_c sigma``, ``sum_c P log P = (sum_c sigma log sigma) / Z - log Z`` and
    ``S_c = sum_m sigma / Z``.
    """
    n, m = u.shape
    b = min(n, ws.rows_per_block(n * m))
    sig_buf, log_buf = ws.get("f_sig", (b, n, m)), ws.get("f_log", (b, n, m))
    gains = np.empty(n)
    log_m = math.log(m)
    for q0 in range(0, n, b):
        q1 = min(n, q0 + b)
        sig, logs = sig_buf[: q1 - q0], log_buf[: q1 - q0]
        np.add(u[None, :, :], u[q0:q1, None, :], out=sig)  # s = u_c + u_q
        np.log(sig, out=logs)
        np.divide(u[None, :, :], sig, out=sig)  # sigma
        z = sig.sum(axis=1)  # (k, M), >= 1/2 thanks to c = q
        slogs = np.einsum("bcm,cm->bm", sig, log_u) - np.einsum("bcm,bcm->bm", sig, logs)
        plogp = (slogs / z - np.log(z)).sum(axis=1)
        s = np.einsum("bcm,bm->bc", sig, 1.0 / z)
        gains[q0:q1] = log_m + (plogp - xlogx(s).sum(axis=1)) / m
    return gains


def _preference_gains_factored(u: np.ndarray, log_u: np.ndarray, ws: GainWorkspace) -> np.ndarray:
    """Preference gains of the pairs i < j with ``P(i) = u_i / (u_i + u_j)``: per entry
    one add, one log, one reciprocal and fused multiply-sums (einsum), no exp.

    With ``s = u_i + u_j`` and ``a = u log u``:
    ``sum_c P log P = (a_i + a_j) / s - log s``, ``S_i = sum_m u_i / s``, ``S_j = sum_m u_j / s``.
    """
    n, m = u.shape
    b = min(n, ws.rows_per_block(n * m))
    a = u * log_u
    au = np.stack([a, u], axis=2)  # (N, M, 2): a and u side by side for one batched matmul
    out = np.empty(n * (n - 1) // 2)
    log_m = math.log(m)
    for i0 in range(0, n - 1, b):
        i1 = min(n - 1, i0 + b)
        shape = (i1 - i0, n - i0 - 1, m)  # contiguous views: einsum's fast paths need them
        inv, logs = ws.get("f_sig", shape), ws.get("f_log", shape)
        np.add(u[None, i0 + 1 :, :], u[i0:i1, None, :], out=inv)  # s = u_i + u_j, j > i0
        np.log(inv, out=logs)
        log_sum = logs.sum(axis=2)
        np.reciprocal(inv, out=inv)
        own = np.matmul(inv, au[i0:i1])  # (k, J, 2): sums over m of a_i / s and u_i / s
        a_j = np.einsum("bjm,jm->bj", inv, a[i0 + 1 :])  # sum over m of a_j / s
        s_j = np.einsum("bjm,jm->bj", inv, u[i0 + 1 :])  # sum over m of u_j / s
        plogp = own[..., 0] + a_j - log_sum
        _scatter_triu(out, n, i0, log_m + (plogp - xlogx(own[..., 1]) - xlogx(s_j)) / m)
    return out


def _scatter_triu(out: np.ndarray, n: int, i0: int, block: np.ndarray) -> None:
    """Write rows i0.. of the pair gains (block[r, c] is pair (i0 + r, i0 + 1 + c)) into
    ``out`` in ``numpy.triu_indices(n, 1)`` order, keeping only pairs j > i."""
    for r in range(block.shape[0]):
        i = i0 + r
        start = i * (2 * n - i - 1) // 2
        out[start : start + n - 1 - i] = block[r, r:]


def correction_gains(r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto") -> np.ndarray:
    """Gain of every correction query q in T, shape (N,) (Eq. 7/62, normalised).

    The paper's ratio ``e(c) / (e(c) + e(q))`` is not a distribution over the
    choice set c in T; as in the reference implementation it is normalised over
    c (c = q, "no change", included):
    ``P(c | q, w) = sigmoid(R_c - R_q) / sum_c' sigmoid(R_c' - R_q)``.

    ``kernel``: ``"factored"`` (fast; needs a reward spread <= FACTORED_RANGE per
    sample), ``"stable"`` (any spread) or ``"auto"`` (factored when it applies).
    """
    ws = workspace or GainWorkspace()
    factored = _pick(r, kernel)
    if factored is not None:
        return _correction_gains_factored(*factored, ws)
    return _correction_gains_stable(r, ws)


def preference_gains(r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto") -> np.ndarray:
    """Gain of every unordered pair i < j, in ``numpy.triu_indices(N, 1)`` order (Eq. 6/59).

    Only the upper triangle is computed: a pair's gain does not depend on the
    order in which its two trajectories are shown.  ``kernel`` as for
    :func:`correction_gains`.
    """
    ws = workspace or GainWorkspace()
    n = r.shape[0]
    if n < 2:
        raise ConfigurationError(f"preference queries need N >= 2 trajectories, got N={n}")
    factored = _pick(r, kernel)
    return _preference_gains_factored(*factored, ws) if factored is not None else _preference_gains_stable(r, ws)


def _checked(kernel):
    def run(interaction, r, workspace):
        interaction.check_samples(r.shape[0])
        return kernel(r, workspace)

    return run


#: interaction-type name -> ``kernel(interaction, r, workspace)``: the blocked fast path of
#: the built-in types; any other type's gains come from its dense log probabilities
GAIN_KERNELS = {
    "demonstration": lambda interaction, r, workspace: demonstration_gain(r),
    "preference": _checked(preference_gains),
    "correction": _checked(correction_gains),
    "binary": _checked(lambda r, workspace: binary_gains(r)),
}


def gains(interaction, r: np.ndarray, workspace: GainWorkspace | None = None) -> np.ndarray:
    """Expected information gain (Eq. 9, divided by M) of every query of ``interaction``,
    shape (Q,) in its ``query_order``: the blocked kernel of a built-in type, or the
    dense formula from ``interaction.log_probabilities(r)`` for any other."""
    kernel = GAIN_KERNELS.get(interaction.name)
    if kernel is None:
        return gain_from_log_probabilities(interaction.log_probabilities(r))
    return kernel(interaction, r, workspace)

