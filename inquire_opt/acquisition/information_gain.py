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

Precision (``GainWorkspace(precision=...)``): ``"float64"`` (the default) returns
every gain in float64; ``"float32-screened"`` computes the preference and
correction gains in float32 and rescores in float64 the queries that can be the
best (:mod:`.screening`): the argmax and the maximum are bit for bit those of
float64, the other values are screening values.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import DTypeLike

from inquire_opt.acquisition import screening
from inquire_opt.acquisition._blocks import scatter_triu as _scatter_triu
from inquire_opt.acquisition._blocks import xlogx
from inquire_opt.acquisition.factored import FACTORED_RANGE, KERNELS
from inquire_opt.acquisition.factored import correction_gains_factored as _correction_gains_factored
from inquire_opt.acquisition.factored import pair_rows_cost as _pair_rows_cost
from inquire_opt.acquisition.factored import pick as _pick
from inquire_opt.acquisition.factored import preference_gains_factored as _preference_gains_factored
from inquire_opt.acquisition.float32 import correction_screen, dense_screen, factor32, preference_screen
from inquire_opt.core.response import binary_log_probabilities, demonstration_log_probabilities, reward_matrix
from inquire_opt.errors import ConfigurationError, ShapeError
from inquire_opt.registry import load_entry_point

if TYPE_CHECKING:
    from inquire_opt.core.interactions import InteractionType

#: a gain or volume kernel: ``kernel(interaction, r, workspace=None, **options) -> (Q,) scores``
Kernel = Callable[..., np.ndarray]

__all__ = [
    "gains",
    "resolve_kernel",
    "kernel_reference",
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
    """Reusable scratch buffers for the blocked gain kernels, and their precision.

    ``get(name, shape, dtype)`` returns a view of a buffer that is allocated on
    first use and only re-allocated when a larger one is needed, so repeated
    queries at the same (N, M) allocate nothing (and pay no first-touch page
    faults).  ``block_bytes`` bounds the size of each buffer and so the memory
    of query generation.

    ``precision``: ``"float64"`` (every gain exact to float64), or
    ``"float32-screened"`` for callers that use only the argmax and the maximum of
    the gains, as agents do: the preference and correction kernels screen in float32
    and decide in float64 (:mod:`.screening`); ``last_screening`` then tells what the
    last screened call rescored.
    """

    def __init__(self, block_bytes: int = DEFAULT_BLOCK_BYTES, *, precision: str = "float64") -> None:
        if block_bytes < 8:
            raise ConfigurationError(f"block_bytes must be >= 8, got {block_bytes}")
        if precision not in screening.PRECISIONS:
            raise ConfigurationError(f"unknown gain precision {precision!r}; known: {', '.join(screening.PRECISIONS)}")
        self.block_bytes = int(block_bytes)
        self.precision = precision
        self.last_screening: screening.Screening | None = None
        self.screen_rest: dict[str, int] = {}  # kernel -> float64 calls left before screening again
        self._buffers: dict[str, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: DTypeLike = np.float64) -> np.ndarray:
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


def _screens(ws: GainWorkspace) -> bool:
    """Whether ``ws`` asks for float32 screening; if so its ``last_screening`` is reset
    (the call sets it again when it screens)."""
    if getattr(ws, "precision", "float64") != "float32-screened":
        return False
    ws.last_screening = None
    return True


def gain_from_log_probabilities(log_p: np.ndarray, workspace: GainWorkspace | None = None) -> np.ndarray:
    """Gains (Q,) from log choice probabilities ``log_p`` (Q, C, M), all finite.

    With a ``"float32-screened"`` workspace the formula screens in float32 and only the
    argmax and maximum are exact (:mod:`.screening`)."""
    log_p = np.asarray(log_p, dtype=float)
    if log_p.ndim != 3:
        raise ShapeError(f"log probabilities must be (Q, C, M), got {log_p.shape=}")
    if workspace is None or not _screens(workspace) or log_p.shape[0] < 2:
        return _dense_gains(log_p)
    _, c, m = log_p.shape
    bound = screening.dense_bound(c, m) + screening.dense_bound(c, m, float64=True)
    return screening.decide(
        workspace,
        "dense",
        lambda: (dense_screen(log_p), bound),
        lambda rows: _dense_gains(log_p[rows]),
        lambda: _dense_gains(log_p),
    )


def _dense_gains(log_p: np.ndarray) -> np.ndarray:
    m = log_p.shape[2]
    p = np.exp(log_p)
    s = p.sum(axis=2)
    plogp = np.einsum("qcm,qcm->q", p, log_p)
    gains: np.ndarray = math.log(m) + (plogp - xlogx(s).sum(axis=1)) / m
    return gains


def demonstration_gain(r: np.ndarray) -> np.ndarray:
    """Gain of the single demonstration query, shape (1,)."""
    return gain_from_log_probabilities(demonstration_log_probabilities(r))


def binary_gains(r: np.ndarray, workspace: GainWorkspace | None = None) -> np.ndarray:
    """Gain of every binary query q in T, shape (N,); ``workspace`` gives the precision of
    the gain formula (its log probabilities stay float64: N x M entries, not N^2 M)."""
    return gain_from_log_probabilities(binary_log_probabilities(r), workspace)


def _sigmoid_softplus(
    d: np.ndarray, a: np.ndarray, sp: np.ndarray, inv: np.ndarray, mask: np.ndarray, tmp: np.ndarray
) -> None:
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


def correction_gains(r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto") -> np.ndarray:
    """Gain of every correction query q in T, shape (N,) (Eq. 7/62, normalised).

    The paper's ratio ``e(c) / (e(c) + e(q))`` is not a distribution over the
    choice set c in T; as in the reference implementation it is normalised over
    c (c = q, "no change", included):
    ``P(c | q, w) = sigmoid(R_c - R_q) / sum_c' sigmoid(R_c' - R_q)``.

    ``kernel``: ``"factored"`` (fast; needs a reward spread <= FACTORED_RANGE per
    sample), ``"stable"`` (any spread) or ``"auto"`` (factored when it applies).
    With a ``"float32-screened"`` workspace the factored kernel screens in float32
    (spreads <= screening.FLOAT32_RANGE) and only the argmax and maximum are exact.
    """
    ws = workspace or GainWorkspace()
    screens = _screens(ws)
    factored = _pick(r, kernel)
    if factored is None:
        return _correction_gains_stable(r, ws)
    f32 = factor32(*factored) if screens else None
    if f32 is None:
        return _correction_gains_factored(*factored, ws)
    n, m = r.shape

    def screen() -> tuple[np.ndarray, float]:
        values, h, kt = correction_screen(f32, ws)
        bound = screening.correction_bound(n, m, f32.spread, h=h, kt=kt)
        return values, bound + screening.correction_bound(n, m, f32.spread, float64=True)

    return screening.decide(
        ws,
        "correction",
        screen,
        lambda rows: _correction_gains_factored(*factored, ws, rows=rows),
        lambda: _correction_gains_factored(*factored, ws),
    )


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
    screens = _screens(ws)
    factored = _pick(r, kernel)
    if factored is None:
        return _preference_gains_stable(r, ws)
    f32 = factor32(*factored) if screens else None
    if f32 is None:
        return _preference_gains_factored(*factored, ws)
    n = r.shape[0]
    m = r.shape[1]
    bound = screening.preference_bound(m, f32.spread) + screening.preference_bound(m, f32.spread, float64=True)
    return screening.decide(
        ws,
        "preference",
        lambda: (preference_screen(f32, ws), bound),
        lambda pairs: _preference_gains_factored(*factored, ws, pairs=pairs),
        lambda: _preference_gains_factored(*factored, ws),
        cost=lambda pairs: _pair_rows_cost(n, pairs),
    )


def _checked(kernel: Callable[[np.ndarray, GainWorkspace | None], np.ndarray]) -> Kernel:
    def run(interaction: InteractionType, r: np.ndarray, workspace: GainWorkspace | None = None) -> np.ndarray:
        interaction.check_samples(r.shape[0])
        return kernel(r, workspace)

    return run


# The fast kernels of the paper's four types, named by the types' own ``gain_kernel``
# references: ``kernel(interaction, r, workspace) -> (Q,) gains`` in the type's query order.
def demonstration_kernel(
    interaction: InteractionType, r: np.ndarray, workspace: GainWorkspace | None = None
) -> np.ndarray:
    return demonstration_gain(r)


preference_kernel = _checked(preference_gains)
correction_kernel = _checked(correction_gains)
binary_kernel = _checked(binary_gains)

_RESOLVED: dict[object, Kernel] = {}


def resolve_kernel(reference: object) -> Kernel:
    """A kernel from a callable or a ``"module:attr"`` reference (imported once, then cached)."""
    if callable(reference):
        return cast(Kernel, reference)
    if reference not in _RESOLVED:
        kernel = load_entry_point(str(reference))
        if not callable(kernel):
            raise ConfigurationError(f"the gain kernel reference {reference!r} names {kernel!r}, which is not callable")
        _RESOLVED[reference] = kernel
    return _RESOLVED[reference]


def gains(interaction: InteractionType, r: np.ndarray, workspace: GainWorkspace | None = None) -> np.ndarray:
    """Expected information gain (Eq. 9, divided by M) of every query of ``interaction``,
    shape (Q,) in its ``query_order``: the type's own fast kernel (its ``gain_kernel``), or
    the dense formula from ``interaction.log_probabilities(r)`` for a type that names none."""
    reference = kernel_reference(interaction, "gain_kernel")
    if reference is None:
        return gain_from_log_probabilities(interaction.log_probabilities(r), workspace)
    return resolve_kernel(reference)(interaction, r, workspace)


def kernel_reference(interaction: InteractionType, attribute: str) -> Any:
    """The type's kernel attribute as written (a function set in a class body is not bound)."""
    reference = inspect.getattr_static(interaction, attribute, None)
    if isinstance(reference, (staticmethod, classmethod)):
        reference = reference.__get__(None, type(interaction))
    return reference
