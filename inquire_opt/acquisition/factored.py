"""The float64 factored kernels: preference and correction gains from ``u = exp(R - max R)``.

Used by :func:`.information_gain.preference_gains` and
:func:`.information_gain.correction_gains` when the reward spread allows
(:data:`FACTORED_RANGE`); they also rescore, bit for bit, the candidates of the
float32 screening (:mod:`.screening`): ``rows`` / ``pairs`` options.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from inquire_opt.acquisition._blocks import scatter_triu as _scatter_triu
from inquire_opt.acquisition._blocks import xlogx
from inquire_opt.errors import ConfigurationError

if TYPE_CHECKING:
    from inquire_opt.acquisition.information_gain import GainWorkspace

__all__ = [
    "FACTORED_RANGE",
    "KERNELS",
    "factor",
    "pick",
    "correction_gains_factored",
    "preference_gains_factored",
    "pair_rows",
    "pair_rows_cost",
]


#: largest per-column spread of R (max - min) for which the factored kernels are used:
#: ``u = exp(R - max)`` then stays a normal double (e^-600 ~ 3e-261), so no ratio of u's
#: loses precision; beyond it the difference-based kernels are exact for any range
FACTORED_RANGE = 600.0
KERNELS = ("auto", "factored", "stable")
#: ``(u, log u)``, each (N, M)
Factors = tuple[np.ndarray, np.ndarray]


def factor(r: np.ndarray) -> Factors | None:
    """``u = exp(R - max_t R)`` (N, M) and ``log u``, or None when R's spread is too wide."""
    spread = float(np.max(r.max(axis=0) - r.min(axis=0)))
    if spread > FACTORED_RANGE:
        return None
    log_u = r - r.max(axis=0, keepdims=True)
    return np.exp(log_u), log_u


def pick(r: np.ndarray, kernel: str) -> Factors | None:
    if kernel not in KERNELS:
        raise ConfigurationError(f"unknown gain kernel {kernel!r}; known: {', '.join(KERNELS)}")
    factored = factor(r) if kernel != "stable" else None
    if kernel == "factored" and factored is None:
        raise ConfigurationError(
            f"the factored kernel needs a reward spread <= {FACTORED_RANGE} per weight sample; use 'stable' or 'auto'"
        )
    return factored


def correction_gains_factored(
    u: np.ndarray, log_u: np.ndarray, ws: GainWorkspace, rows: Sequence[int] | np.ndarray | None = None
) -> np.ndarray:
    """Correction gains with ``e^{R_c - R_q} = u_c / u_q``: per entry one add, one log,
    one division and three fused multiply-sums (einsum), no exp.

    With ``s = u_c + u_q``: ``sigma = u_c / s``, ``log sigma = log u_c - log s``,
    ``Z = sum_c sigma``, ``sum_c P log P = (sum_c sigma log sigma) / Z - log Z`` and
    ``S_c = sum_m sigma / Z``.  ``rows`` (ascending query indices): the gains of those
    rows only, each computed alone in the buffer slot it has in the whole pass, so
    bit for bit the whole pass's values (the float64 rescoring of :mod:`.screening`).
    """
    n, m = u.shape
    b = min(n, ws.rows_per_block(n * m))
    sig_buf, log_buf = ws.get("f_sig", (b, n, m)), ws.get("f_log", (b, n, m))
    spans = [(q0, min(n, q0 + b), 0) for q0 in range(0, n, b)] if rows is None else [(q, q + 1, q % b) for q in rows]
    gains = np.empty(n if rows is None else len(spans))
    log_m = math.log(m)
    at = 0
    for q0, q1, slot in spans:
        sig, logs = sig_buf[slot : slot + q1 - q0], log_buf[slot : slot + q1 - q0]
        np.add(u[None, :, :], u[q0:q1, None, :], out=sig)  # s = u_c + u_q
        np.log(sig, out=logs)
        np.divide(u[None, :, :], sig, out=sig)  # sigma
        z = sig.sum(axis=1)  # (k, M), >= 1/2 thanks to c = q
        slogs = np.einsum("bcm,cm->bm", sig, log_u) - np.einsum("bcm,bcm->bm", sig, logs)
        plogp = (slogs / z - np.log(z)).sum(axis=1)
        s = np.einsum("bcm,bm->bc", sig, 1.0 / z)
        gains[at : at + q1 - q0] = log_m + (plogp - xlogx(s).sum(axis=1)) / m
        at += q1 - q0
    return gains


def preference_gains_factored(
    u: np.ndarray, log_u: np.ndarray, ws: GainWorkspace, pairs: np.ndarray | None = None
) -> np.ndarray:
    """Preference gains of the pairs i < j with ``P(i) = u_i / (u_i + u_j)``: per entry
    one add, one log, one reciprocal and fused multiply-sums (einsum), no exp.

    With ``s = u_i + u_j`` and ``a = u log u``:
    ``sum_c P log P = (a_i + a_j) / s - log s``, ``S_i = sum_m u_i / s``, ``S_j = sum_m u_j / s``.
    ``pairs`` (ascending triu indices): the gains of those pairs only, from their rows i
    computed alone in the buffer slot and block shape they have in the whole pass (its
    batched matmul rounds by the block's column count), so bit for bit its values.
    """
    n, m = u.shape
    b = min(n, ws.rows_per_block(n * m))
    a = u * log_u
    au = np.stack([a, u], axis=2)  # (N, M, 2): a and u side by side for one batched matmul
    log_m = math.log(m)
    if pairs is None:
        out = np.empty(n * (n - 1) // 2)
        for i0 in range(0, n - 1, b):
            i1 = min(n - 1, i0 + b)
            _scatter_triu(out, n, i0, _preference_rows(u, a, au, ws, i0, i1, i0, i1, log_m))
        return out
    starts, rows = pair_rows(n, pairs)
    out = np.empty(len(pairs))
    for i in np.unique(rows):
        i0 = i // b * b
        values = _preference_rows(u, a, au, ws, i0, min(n - 1, i0 + b), i, i + 1, log_m)[0]
        mine = rows == i
        out[mine] = values[pairs[mine] - starts[i] + i - i0]  # pair (i, j) is column j - i0 - 1
    return out


def pair_rows(n: int, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The triu index of each row's first pair (i, i + 1), and the row i of every pair."""
    starts = np.arange(n - 1) * (2 * n - np.arange(n - 1) - 1) // 2
    return starts, np.searchsorted(starts, pairs, side="right") - 1


def pair_rows_cost(n: int, pairs: np.ndarray) -> float:
    """The share of the whole preference pass that rescoring ``pairs`` costs: its rows are
    computed whole, row i over about n - i columns."""
    rows = np.unique(pair_rows(n, pairs)[1])
    return float(np.sum(n - rows)) / (n * (n + 1) / 2 - 1)


def _preference_rows(
    u: np.ndarray, a: np.ndarray, au: np.ndarray, ws: GainWorkspace, i0: int, i1: int, lo: int, hi: int, log_m: float
) -> np.ndarray:
    """Pair gains (hi - lo, n - i0 - 1) of rows lo..hi of the block [i0, i1) (columns j > i0),
    computed in the rows' own slots of the block's buffers."""
    n, m = u.shape
    shape = (i1 - i0, n - i0 - 1, m)  # contiguous views: einsum's fast paths need them
    inv, logs = ws.get("f_sig", shape)[lo - i0 : hi - i0], ws.get("f_log", shape)[lo - i0 : hi - i0]
    np.add(u[None, i0 + 1 :, :], u[lo:hi, None, :], out=inv)  # s = u_i + u_j, j > i0
    np.log(inv, out=logs)
    log_sum = logs.sum(axis=2)
    np.reciprocal(inv, out=inv)
    own = np.matmul(inv, au[lo:hi])  # (k, J, 2): sums over m of a_i / s and u_i / s
    a_j = np.einsum("bjm,jm->bj", inv, a[i0 + 1 :])  # sum over m of a_j / s
    s_j = np.einsum("bjm,jm->bj", inv, u[i0 + 1 :])  # sum over m of u_j / s
    plogp = own[..., 0] + a_j - log_sum
    gains: np.ndarray = log_m + (plogp - xlogx(own[..., 1]) - xlogx(s_j)) / m
    return gains
