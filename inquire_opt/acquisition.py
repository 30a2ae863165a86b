"""Acquisition functions: how good each query of one interaction type is.

An acquisition function scores every query of one interaction type from the
reward matrix ``R = beta * Phi @ Omega.T`` (N, M) (see :func:`gain.reward_matrix`)
and returns one score per query, in that type's ``query_order`` (the order of
:meth:`InteractionType.gains` and :meth:`InteractionType.make_query`).  An agent
asks, per type, the query of highest score and chooses the type by Eq. 10.
They are found by name through :data:`ACQUISITIONS`:

- ``"information-gain"``: the expected information gain of Eq. 9 (INQUIRE);
- ``"volume-removal"``: the expected volume removed (Sadigh et al. 2017), which
  DemPref (Palan et al. 2019) maximises;
- ``"random"``: uniform random scores, so the best query is a uniformly random one.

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

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from . import gain as _gain
from .errors import ConfigurationError, ShapeError
from .gain import GainWorkspace
from .interactions import Binary, Correction, Demonstration, InteractionType, Preference
from .registry import Registry

__all__ = [
    "Acquisition",
    "InformationGain",
    "VolumeRemoval",
    "RandomAcquisition",
    "ACQUISITIONS",
    "get_acquisition",
    "register_acquisition",
    "expected_removal",
    "volume_removal_from_log_probabilities",
    "demonstration_volume_removal",
    "preference_volume_removal",
    "correction_volume_removal",
    "binary_volume_removal",
]


# --------------------------------------------------------------------------- formulas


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
    return before.sum(axis=-1)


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
    return expected_removal(np.exp(_gain.demonstration_log_probabilities(r)[0]).mean(axis=1))[None]


def binary_volume_removal(r: np.ndarray) -> np.ndarray:
    """Volume removal (N,) of the binary queries: ``2 Pbar(+) Pbar(-)`` with the paper's
    binary model of :func:`gain.binary_log_probabilities` (Eq. 8/63-65)."""
    return volume_removal_from_log_probabilities(_gain.binary_log_probabilities(r))


def preference_volume_removal(
    r: np.ndarray, workspace: GainWorkspace | None = None, *, kernel: str = "auto"
) -> np.ndarray:
    """Volume removal of every pair i < j, in ``numpy.triu_indices(N, 1)`` order:
    ``2 Pbar(i) Pbar(j)`` with ``Pbar(i) = mean_m sigmoid(R_i - R_j)`` and ``Pbar(j)``
    likewise (both summed, so the smaller one keeps its relative precision).

    ``kernel`` as for :func:`gain.preference_gains`: ``"factored"`` (needs a reward
    spread <= ``FACTORED_RANGE`` per weight sample), ``"stable"`` or ``"auto"``.
    """
    ws = workspace or GainWorkspace()
    n, m = r.shape
    if n < 2:
        raise ConfigurationError(f"preference queries need N >= 2 trajectories, got N={n}")
    factored = _gain._pick(r, kernel)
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
        _gain._scatter_triu(out, n, i0, s_i)
    return out


def _sigmoid_halves(r_a, r_b, ws: GainWorkspace, shape):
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


def _stable_pair_sums(r_i, r_j, ws: GainWorkspace, shape):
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
    correction model of :meth:`interactions.Correction.log_probabilities`:
    ``P(c | q, w) = sigmoid(R_c - R_q) / sum_c' sigmoid(R_c' - R_q)`` over c in T
    (c = q included), ``Pbar(c | q) = mean_m P(c | q, w_m)``, ``VR = 1 - sum_c Pbar^2``.

    ``kernel`` as for :func:`preference_volume_removal`.
    """
    ws = workspace or GainWorkspace()
    n, m = r.shape
    factored = _gain._pick(r, kernel)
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


def _stable_sigmoid_block(r_q, r_c, ws: GainWorkspace, shape):
    """``sigmoid(R_c - R_q)`` over the broadcast block, in a workspace buffer."""
    a, inv, mask = _sigmoid_halves(r_q, r_c, ws, shape)
    np.copyto(a, inv, where=mask)  # sigmoid(D)
    return a


# --------------------------------------------------------------------------- the interface


class Acquisition(ABC):
    """Scores every query of one interaction type; the agent asks the highest.

    ``acquisition(interaction, r, workspace=..., rng=...)`` returns a float array of
    ``interaction.num_queries(N)`` scores in ``interaction.query_order``.
    ``dense(interaction, r, rng=...)`` is the same from the dense
    ``interaction.log_probabilities(r)`` (Q, C, M), for small N and tests.
    """

    name: ClassVar[str]

    @abstractmethod
    def __call__(
        self,
        interaction: InteractionType,
        r: np.ndarray,
        *,
        workspace: GainWorkspace | None = None,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """One score per query of ``interaction``, in its ``query_order``."""

    def dense(
        self, interaction: InteractionType, r: np.ndarray, *, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """The scores from the dense log probabilities (small N)."""
        return self(interaction, r, rng=rng)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class InformationGain(Acquisition):
    """Expected information gain (Eq. 9, divided by M):
    ``(1/M) sum_c sum_m P log(M P / sum_m' P)``, the type's own ``gains``."""

    name = "information-gain"

    def __call__(self, interaction, r, *, workspace=None, rng=None):
        return interaction.gains(r, workspace)

    def dense(self, interaction, r, *, rng=None):
        return _gain.gain_from_log_probabilities(interaction.log_probabilities(r))


class VolumeRemoval(Acquisition):
    """Expected volume removed (Sadigh et al. 2017; DemPref, Palan et al. 2019):
    ``1 - sum_c Pbar(c|q)^2`` with ``Pbar(c|q) = mean over the M samples of P(c|q,w)``.

    Blocked kernels for the four built-in types (``kernel`` as for the gain
    kernels); any other registered type falls back to its dense
    ``log_probabilities``.
    """

    name = "volume-removal"

    def __init__(self, kernel: str = "auto") -> None:
        if kernel not in _gain.KERNELS:
            raise ConfigurationError(f"unknown volume-removal kernel {kernel!r}; known: {', '.join(_gain.KERNELS)}")
        self.kernel = kernel

    def __call__(self, interaction, r, *, workspace=None, rng=None):
        if isinstance(interaction, Preference):
            interaction.check_samples(r.shape[0])
            return preference_volume_removal(r, workspace, kernel=self.kernel)
        if isinstance(interaction, Correction):
            interaction.check_samples(r.shape[0])
            return correction_volume_removal(r, workspace, kernel=self.kernel)
        if isinstance(interaction, Demonstration):
            return demonstration_volume_removal(r)
        if isinstance(interaction, Binary):
            return binary_volume_removal(r)
        return self.dense(interaction, r)

    def dense(self, interaction, r, *, rng=None):
        return volume_removal_from_log_probabilities(interaction.log_probabilities(r))

    def __repr__(self) -> str:
        return f"VolumeRemoval(kernel={self.kernel!r})"


class RandomAcquisition(Acquisition):
    """Uniform random scores in [0, 1) drawn from ``rng``: the argmax is a uniformly
    random query of the type.  (Across types, Eq. 10 then favours types with more
    queries, whose maximum of uniforms is larger.)"""

    name = "random"

    def __call__(self, interaction, r, *, workspace=None, rng=None):
        if rng is None:
            raise ConfigurationError("the random acquisition needs an rng (a numpy Generator)")
        return rng.random(interaction.num_queries(r.shape[0]))


ACQUISITIONS: Registry[Acquisition] = Registry("acquisition function")


def register_acquisition(acquisition: Acquisition, *, replace: bool = False) -> None:
    """Add an acquisition function instance to :data:`ACQUISITIONS` under its ``name``."""
    ACQUISITIONS.register(acquisition.name, acquisition, replace=replace)


for _acq in (InformationGain(), VolumeRemoval(), RandomAcquisition()):
    register_acquisition(_acq)


def get_acquisition(acquisition: "str | Acquisition") -> Acquisition:
    """The registered acquisition function called ``acquisition`` (an instance passes through)."""
    if isinstance(acquisition, Acquisition):
        return acquisition
    return ACQUISITIONS.get(acquisition)
