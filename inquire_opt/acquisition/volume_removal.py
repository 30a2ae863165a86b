"""Expected volume removal (Sadigh et al. 2017), the acquisition DemPref maximises.

Volume removal.  With ``Pbar(c | q) = (1/M) sum_m P(c | q, w_m)`` the belief
mass that remains after the answer c is ``Pbar(c | q)``, so the expected
fraction removed is

    VR(q) = sum_c Pbar(c|q) (1 - Pbar(c|q)) = 1 - sum_c Pbar(c|q)^2.

It is computed as ``sum_c Pbar(c) * sum_{c' != c} Pbar(c')`` from sums of
non-negative terms only, so a query whose answer is almost certain gets a small
score with full relative precision instead of the cancellation of
``1 - sum Pbar^2``.  Preference and correction touch N^2 M entries: like the
gain kernels they run in blocks of query rows into the reused buffers of a
:class:`GainWorkspace`, with a factored kernel (``u = exp(R - max)``; one add and
one division per entry) when the reward spread allows it and a difference-based
stable kernel (one ``exp`` per entry) for any spread.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from inquire_opt.acquisition import information_gain as _gain
from inquire_opt.acquisition._blocks import scatter_triu
from inquire_opt.acquisition.factored import pick
from inquire_opt.acquisition.information_gain import GainWorkspace
from inquire_opt.core.response import demonstration_log_probabilities

if TYPE_CHECKING:
    from inquire_opt.core.interactions import InteractionType
from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = [
    "expected_removal",
    "volume_removal_from_log_probabilities",
    "demonstration_volume_removal",
    "preference_volume_removal",
    "correction_volume_removal",
    "binary_volume_removal",
]


def expected_removal(pbar: np.ndarray) -> np.ndarray:
    """``sum_c pbar_c * sum_{c' != c} pbar_c'`` over the last axis (= ``1 - sum_c pbar_c^2``
    when the choices' mean probabilities sum to one), from non-negative terms only.

    The sum over the other choices is an exclusive prefix sum plus an exclusive
    suffix sum, so no difference of nearly equal numbers is ever taken.
    """
    pbar = np.asarray(pbar, dtype=float)
    before = np.zeros_like(pbar)
    np.cumsum(pbar[..., :-1], axis=-1, out=before[..., 1:])
    after = np.zeros_like(pbar)
    np.cumsum(pbar[..., :0:-1], axis=-1, out=after[..., -2::-1])
    before += after
    before *= pbar
    removal: np.ndarray = before.sum(axis=-1)
    return removal


def volume_removal_from_log_probabilities(log_p: np.ndarray) -> np.ndarray:
    """Dense volume removal (Q,) from log choice probabilities ``log_p`` (Q, C, M):
    ``1 - sum_c Pbar(c|q)^2`` with ``Pbar = mean over M of exp(log_p)``.  For small
    problems (tests, inspection): it holds the whole (Q, C, M) tensor."""
    log_p = np.asarray(log_p, dtype=float)
    if log_p.ndim != 3:
        raise ShapeError(f"log probabilities must be (Q, C, M), got {log_p.shape=}")
    return expected_removal(np.exp(log_p).mean(axis=2))


def demonstration_volume_removal(r: np.ndarray) -> np.ndarray:
    """Volume removal (1,) of the demonstration query: ``Pbar(c) = mean_m softmax_c R[:, m]``."""
    return expected_removal(np.exp(demonstration_log_probabilities(r)[0]).mean(axis=1))[None]


def binary_volume_removal(r: np.ndarray) -> np.ndarray:
    """Volume removal (N,) of the binary queries: ``2 Pbar(+) Pbar(-)`` with the paper's
    binary model of :func:`~inquire_opt.core.response.binary_log_probabilities` (Eq. 8/63-65)."""
    return volume_removal_from_log_probabilities(_gain.binary_log_probabilities(r))


def preference_volume_removal(
    r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto"
) -> np.ndarray:
    """Volume removal of every pair i < j, in ``numpy.triu_indices(N, 1)`` order:
    ``2 Pbar(i) Pbar(j)`` with ``Pbar(i) = mean_m sigmoid(R_i - R_j)`` and ``Pbar(j)``
    likewise (both summed, so the smaller one keeps its relative precision).

    ``kernel`` as for :func:`.information_gain.preference_gains`: ``"factored"`` (needs a reward
    spread <= ``FACTORED_RANGE`` per weight sample), ``"stable"`` or ``"auto"``.
    """
    ws = workspace or GainWorkspace()
    n, m = r.shape
    if n < 2:
        raise ConfigurationError(f"preference queries need N >= 2 trajectories, got N={n}")
    factored = pick(r, kernel)
    out = np.empty(n * (n - 1) // 2)
    b = min(n, ws.rows_per_block(n * m))
    scale = 2.0 / (m * m)
    for i0 in range(0, n - 1, b):
        i1 = min(n - 1, i0 + b)
        shape = (i1 - i0, n - i0 - 1, m)  # pairs (i, j) for i in [i0, i1), j in (i0, n)
        if factored is not None:
            u = factored[0]
            inv = ws.get("f_sig", shape)
            np.add(u[None, i0 + 1 :, :], u[i0:i1, None, :], out=inv)  # u_i + u_j
            np.reciprocal(inv, out=inv)
            s_i = np.matmul(inv, u[i0:i1, :, None])[..., 0]  # sum_m u_i / (u_i + u_j)
            s_j = np.einsum("bjm,jm->bj", inv, u[i0 + 1 :])
        else:
            s_i, s_j = _stable_pair_sums(r[i0:i1, None, :], r[None, i0 + 1 :, :], ws, shape)
        s_i *= s_j
        s_i *= scale
        scatter_triu(out, n, i0, s_i)
    return out


def _sigmoid_halves(
    r_a: np.ndarray, r_b: np.ndarray, ws: GainWorkspace, shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """With ``D = R_b - R_a`` over the broadcast block: ``(a, inv, mask)`` holding
    ``sigmoid(-|D|)``, ``sigmoid(|D|)`` and ``D > 0``, from ``exp(-|D|)`` (no overflow
    for any range of R), in workspace buffers."""
    d, a, inv = (ws.get(k, shape) for k in ("d", "a", "inv"))
    mask = ws.get("mask", shape, dtype=bool)
    np.subtract(r_b, r_a, out=d)
    np.greater(d, 0.0, out=mask)
    np.abs(d, out=a)
    np.negative(a, out=a)
    np.exp(a, out=a)
    np.add(a, 1.0, out=inv)
    np.reciprocal(inv, out=inv)  # sigmoid(|D|)
    np.multiply(a, inv, out=a)  # sigmoid(-|D|)
    return a, inv, mask


def _stable_pair_sums(
    r_i: np.ndarray, r_j: np.ndarray, ws: GainWorkspace, shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """``(sum_m sigmoid(R_i - R_j), sum_m sigmoid(R_j - R_i))`` over the last axis of the
    broadcast block: each from its own sigmoid, so the smaller keeps its precision."""
    a, inv, mask = _sigmoid_halves(r_i, r_j, ws, shape)
    d = ws.get("d", shape)
    np.copyto(d, a)
    np.copyto(d, inv, where=mask)  # sigmoid(D) = P(j)
    s_j = d.sum(axis=-1)
    np.logical_not(mask, out=mask)
    np.copyto(a, inv, where=mask)  # sigmoid(-D) = P(i)
    s_i = a.sum(axis=-1)
    return s_i, s_j


def correction_volume_removal(
    r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto"
) -> np.ndarray:
    """Volume removal of every correction query q in T, shape (N,), with the normalised
    correction model of :meth:`~inquire_opt.core.interactions.Correction.log_probabilities`:
    ``P(c | q, w) = sigmoid(R_c - R_q) / sum_c' sigmoid(R_c' - R_q)`` over c in T
    (c = q included), ``Pbar(c | q) = mean_m P(c | q, w_m)``, ``VR = 1 - sum_c Pbar^2``.

    ``kernel`` as for :func:`preference_volume_removal`.
    """
    ws = workspace or GainWorkspace()
    n, m = r.shape
    factored = pick(r, kernel)
    out = np.empty(n)
    b = min(n, ws.rows_per_block(n * m))
    for q0 in range(0, n, b):
        q1 = min(n, q0 + b)
        shape = (q1 - q0, n, m)
        if factored is not None:
            u = factored[0]
            sig = ws.get("f_sig", shape)
            np.add(u[None, :, :], u[q0:q1, None, :], out=sig)  # u_c + u_q
            np.divide(u[None, :, :], sig, out=sig)  # sigmoid(R_c - R_q)
        else:
            sig = _stable_sigmoid_block(r[q0:q1, None, :], r[None, :, :], ws, shape)
        z = sig.sum(axis=1)  # (k, M), >= 1/2 thanks to c = q
        np.reciprocal(z, out=z)
        z /= m
        pbar = np.matmul(sig, z[:, :, None])[..., 0]  # (k, N): Pbar(c | q)
        out[q0:q1] = expected_removal(pbar)
    return out


def _stable_sigmoid_block(r_q: np.ndarray, r_c: np.ndarray, ws: GainWorkspace, shape: tuple[int, ...]) -> np.ndarray:
    """``sigmoid(R_c - R_q)`` over the broadcast block, in a workspace buffer."""
    a, inv, mask = _sigmoid_halves(r_q, r_c, ws, shape)
    np.copyto(a, inv, where=mask)  # sigmoid(D)
    return a


# The fast kernels of the paper's four types, named by the types' own ``volume_kernel``
# references: ``kernel(interaction, r, workspace, kernel=...) -> (Q,)`` in the type's query order.
def demonstration_kernel(
    interaction: InteractionType, r: np.ndarray, workspace: GainWorkspace | None = None, **_: Any
) -> np.ndarray:
    return demonstration_volume_removal(r)


def binary_kernel(
    interaction: InteractionType, r: np.ndarray, workspace: GainWorkspace | None = None, **_: Any
) -> np.ndarray:
    return binary_volume_removal(r)


def preference_kernel(
    interaction: InteractionType, r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto"
) -> np.ndarray:
    interaction.check_samples(r.shape[0])
    return preference_volume_removal(r, workspace, kernel=kernel)


def correction_kernel(
    interaction: InteractionType, r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto"
) -> np.ndarray:
    interaction.check_samples(r.shape[0])
    return correction_volume_removal(r, workspace, kernel=kernel)
