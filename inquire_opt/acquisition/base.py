"""Acquisition functions: how good each query of one interaction type is.

An acquisition function scores every query of one interaction type from the
reward matrix ``R = beta * Phi @ Omega.T`` (N, M) (see :func:`~inquire_opt.core.response.reward_matrix`)
and returns one score per query, in that type's ``query_order`` (the order of
:func:`~inquire_opt.acquisition.information_gain.gains` and :meth:`InteractionType.make_query`).  An agent
asks, per type, the query of highest score and chooses the type by Eq. 10.
They are found by name through :data:`ACQUISITIONS`:

- ``"information-gain"``: the expected information gain of Eq. 9 (INQUIRE);
- ``"volume-removal"``: the expected volume removed (Sadigh et al. 2017), which
  DemPref (Palan et al. 2019) maximises;
- ``"random"``: uniform random scores, so the best query is a uniformly random one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from inquire_opt.acquisition import information_gain as _gain
from inquire_opt.acquisition.information_gain import GainWorkspace
from inquire_opt.acquisition.volume_removal import volume_removal_from_log_probabilities
from inquire_opt.core.interactions import InteractionType
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import Registry, instance_of

__all__ = [
    "Acquisition",
    "InformationGain",
    "VolumeRemoval",
    "RandomAcquisition",
    "ACQUISITIONS",
    "get_acquisition",
    "register_acquisition",
]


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

    def __call__(
        self,
        interaction: InteractionType,
        r: np.ndarray,
        *,
        workspace: GainWorkspace | None = None,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        return _gain.gains(interaction, r, workspace)

    def dense(
        self, interaction: InteractionType, r: np.ndarray, *, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        return _gain.gain_from_log_probabilities(interaction.log_probabilities(r))


class VolumeRemoval(Acquisition):
    """Expected volume removed (Sadigh et al. 2017; DemPref, Palan et al. 2019):
    ``1 - sum_c Pbar(c|q)^2`` with ``Pbar(c|q) = mean over the M samples of P(c|q,w)``.

    A type's own fast kernel when it names one (its ``volume_kernel``; ``kernel`` as for
    the gain kernels: ``"auto"``, ``"factored"`` or ``"stable"``); any other type falls back
    to its dense ``log_probabilities``.
    """

    name = "volume-removal"

    def __init__(self, kernel: str = "auto") -> None:
        if kernel not in _gain.KERNELS:
            raise ConfigurationError(f"unknown volume-removal kernel {kernel!r}; known: {', '.join(_gain.KERNELS)}")
        self.kernel = kernel

    def __call__(
        self,
        interaction: InteractionType,
        r: np.ndarray,
        *,
        workspace: GainWorkspace | None = None,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        reference = _gain.kernel_reference(interaction, "volume_kernel")
        if reference is None:
            return self.dense(interaction, r)
        return _gain.resolve_kernel(reference)(interaction, r, workspace, kernel=self.kernel)

    def dense(
        self, interaction: InteractionType, r: np.ndarray, *, rng: np.random.Generator | None = None
    ) -> np.ndarray:
        return volume_removal_from_log_probabilities(interaction.log_probabilities(r))

    def __repr__(self) -> str:
        return f"VolumeRemoval(kernel={self.kernel!r})"


class RandomAcquisition(Acquisition):
    """Uniform random scores in [0, 1) drawn from ``rng``: the argmax is a uniformly
    random query of the type.  (Across types, Eq. 10 then favours types with more
    queries, whose maximum of uniforms is larger.)"""

    name = "random"

    def __call__(
        self,
        interaction: InteractionType,
        r: np.ndarray,
        *,
        workspace: GainWorkspace | None = None,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        if rng is None:
            raise ConfigurationError("the random acquisition needs an rng (a numpy Generator)")
        return rng.random(interaction.num_queries(r.shape[0]))


ACQUISITIONS: Registry[Acquisition] = Registry(
    "acquisition function", group="inquire_opt.acquisitions", coerce=instance_of(Acquisition)
)


def register_acquisition(acquisition: Acquisition, *, replace: bool = False) -> None:
    """Add an acquisition function instance to :data:`ACQUISITIONS` under its ``name``."""
    ACQUISITIONS.register(acquisition.name, acquisition, replace=replace)


for _acq in (InformationGain(), VolumeRemoval(), RandomAcquisition()):
    register_acquisition(_acq)


def get_acquisition(acquisition: str | Acquisition) -> Acquisition:
    """The registered acquisition function called ``acquisition`` (an instance passes through)."""
    if isinstance(acquisition, Acquisition):
        return acquisition
    return ACQUISITIONS.get(acquisition)
