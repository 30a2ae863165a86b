"""The float32 screening kernels: every preference and correction gain in float32.

They follow the float64 factored kernels of :mod:`.information_gain` with the
tensor entries in float32 (half the bytes, twice the SIMD width) and are written
for a small error bound (:mod:`.screening`): ``u = exp(R - max R)``, ``log u`` and
``u log u`` are computed in float64 and rounded once; the per-query reductions
(N x M and N values, not N^2 M) are finished in float64.  Their values are
screening values, within the bound of the float64 gains; they decide nothing alone.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from inquire_opt.acquisition._blocks import scatter_triu, xlogx
from inquire_opt.acquisition.screening import FLOAT32_RANGE

if TYPE_CHECKING:
    from inquire_opt.acquisition.information_gain import GainWorkspace

__all__ = ["Factored32", "factor32", "correction_screen", "preference_screen", "dense_screen"]

F32 = np.float32


class Factored32:
    """``u = exp(R - max R)`` (N, M), ``log u`` and ``u log u`` in float32, and the
    reward ``spread`` (the largest ``-log u``), from the float64 factors."""

    __slots__ = ("u", "log_u", "a", "spread")

    def __init__(self, u: np.ndarray, log_u: np.ndarray, spread: float) -> None:
        self.u = u.astype(F32)
        self.log_u = log_u.astype(F32)
        self.a = (u * log_u).astype(F32)
        self.spread = spread


def factor32(u: np.ndarray, log_u: np.ndarray) -> Factored32 | None:
    """The float32 factors of the float64 ones, or None when the spread exceeds
    :data:`FLOAT32_RANGE` (then ``exp(-spread)`` is no normal float32)."""
    spread = float(-np.min(log_u))
    if not spread <= FLOAT32_RANGE:
        return None
    return Factored32(u, log_u, spread)


def _rows_per_block(ws: GainWorkspace, row_entries: int) -> int:
    return max(1, ws.block_bytes // (4 * max(1, row_entries)))


def correction_screen(f: Factored32, ws: GainWorkspace) -> tuple[np.ndarray, float, float]:
    """Screening values (N,) of the correction gains (float32 entries, float64 result),
    with the two data terms of their bound (:func:`.screening.correction_bound`): the
    largest ``|B| / Z`` over queries and samples and the largest
    ``(1/M) sum_c S_c |1 + log S_c|`` over queries, as computed.

    Per entry: ``s = u_c + u_q``, ``log s``, ``sigma = u_c / s`` and
    ``log sigma = log u_c - log s`` (one sum of same-signed terms
    ``B = sum_c sigma log sigma`` instead of the float64 kernel's two rho-large sums);
    ``sum_c P log P = B / Z - log Z`` and ``S_c = sum_m sigma / Z`` as in float64, the
    plain sums as matrix-vector products (BLAS, several times faster; any order of
    summation is inside the bound).
    """
    u, log_u = f.u, f.log_u
    n, m = u.shape
    b = min(n, _rows_per_block(ws, n * m))
    sig_buf, log_buf = ws.get("s32_sig", (b, n, m), F32), ws.get("s32_log", (b, n, m), F32)
    ones = np.ones((1, n), F32)
    gains = np.empty(n)
    log_m = math.log(m)
    h = kt = 0.0
    for q0 in range(0, n, b):
        q1 = min(n, q0 + b)
        sig, logs = sig_buf[: q1 - q0], log_buf[: q1 - q0]
        np.add(u[None, :, :], u[q0:q1, None, :], out=sig)  # s = u_c + u_q
        np.log(sig, out=logs)
        np.divide(u[None, :, :], sig, out=sig)  # sigma
        np.subtract(log_u[None, :, :], logs, out=logs)  # log sigma
        z = np.matmul(ones, sig)[:, 0, :].astype(np.float64)  # (k, M), >= 1/2 thanks to c = q
        slogs = np.einsum("bcm,bcm->bm", sig, logs).astype(np.float64)
        plogp = (slogs / z - np.log(z)).sum(axis=1)
        s = np.matmul(sig, (1.0 / z).astype(F32)[:, :, None])[:, :, 0].astype(np.float64)  # S_c
        slog = xlogx(s)
        gains[q0:q1] = log_m + (plogp - slog.sum(axis=1)) / m
        h = max(h, float(np.max(np.abs(slogs) / z)))
        kt = max(kt, float(np.max(np.abs(slog + s).sum(axis=1))) / m)
    return gains, h, kt


def preference_screen(f: Factored32, ws: GainWorkspace) -> np.ndarray:
    """Screening values of the preference gains, in ``numpy.triu_indices(N, 1)`` order:
    the float64 factored kernel's operations on float32 entries (``s = u_i + u_j``,
    ``log s``, ``1/s`` and contractions over the M samples)."""
    u, a = f.u, f.a
    n, m = u.shape
    b = min(n, _rows_per_block(ws, n * m))
    au = np.stack([a, u], axis=2)  # (N, M, 2)
    ones = np.ones((m, 1), F32)
    out = np.empty(n * (n - 1) // 2)
    log_m = math.log(m)
    for i0 in range(0, n - 1, b):
        i1 = min(n - 1, i0 + b)
        shape = (i1 - i0, n - i0 - 1, m)
        inv, logs = ws.get("s32_sig", shape, F32), ws.get("s32_log", shape, F32)
        np.add(u[None, i0 + 1 :, :], u[i0:i1, None, :], out=inv)  # s = u_i + u_j
        np.log(inv, out=logs)
        log_sum = np.matmul(logs, ones)[..., 0].astype(np.float64)  # as a matrix-vector product: 5x a sum
        np.reciprocal(inv, out=inv)
        own = np.matmul(inv, au[i0:i1]).astype(np.float64)  # sums over m of a_i / s and u_i / s
        a_j = np.einsum("bjm,jm->bj", inv, a[i0 + 1 :]).astype(np.float64)
        s_j = np.einsum("bjm,jm->bj", inv, u[i0 + 1 :])
        plogp = own[..., 0] + a_j - log_sum
        scatter_triu(out, n, i0, log_m + (plogp - xlogx(own[..., 1]) - xlogx(s_j)) / m)
    return out


def dense_screen(log_p: np.ndarray) -> np.ndarray:
    """Screening values (Q,) of the dense formula from float64 log probabilities (Q, C, M):
    ``p = exp(log p)`` and its sums in float32 (the sums as matrix-vector products)."""
    q, c, m = log_p.shape
    lp = log_p.astype(F32)
    p = np.exp(lp)
    s = np.matmul(p.reshape(q * c, m), np.ones(m, F32)).reshape(q, c)
    np.multiply(p, lp, out=lp)
    plogp = np.matmul(lp.reshape(q, c * m), np.ones(c * m, F32)).astype(np.float64)
    values: np.ndarray = math.log(m) + (plogp - xlogx(s).sum(axis=1)) / m
    return values
