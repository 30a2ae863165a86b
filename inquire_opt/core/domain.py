"""The domain protocol (Appendix B.1) and the domain registry.

A domain supplies everything the learner, the teacher and the evaluation need
about a task: random query and test states, a random ground-truth weight,
sampling N trajectories from a state, the optimal and least optimal trajectory
for a weight vector, and a distance between trajectories (for corrections).
Implementations live in the ``domains`` package and are registered here by
lazy ``"module:attr"`` entries, so the core never imports them by name.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.interactions import INTERACTIONS
from inquire_opt.core.options import check_options, options_schema
from inquire_opt.core.types import Trajectory, TrajectorySet
from inquire_opt.errors import ConfigurationError, ShapeError
from inquire_opt.registry import Registry, subclass_of

__all__ = ["Domain", "DOMAINS", "make_domain"]


class Domain(ABC):
    """A reward-learning problem with linear reward ``phi(t) . w``."""

    name: ClassVar[str]
    #: interaction types this domain cannot offer (opt-out: every other registered type is offered)
    excluded_interactions: ClassVar[tuple[str, ...]] = ()
    #: False for domains without a state (parameter estimation)
    has_state: ClassVar[bool] = True
    #: feature dimension d
    dim: int
    #: batches of N samples the oracle may draw when rejection-sampling a correction (Eq. 69);
    #: a domain whose rollouts are expensive lowers it
    rejection_rounds: ClassVar[int] = 50
    #: what :meth:`describe_state` measures, for figures of the states an agent chose ("" if nothing)
    state_description: ClassVar[str] = ""

    @abstractmethod
    def random_state(self, rng: np.random.Generator) -> Any:
        """A query or test state."""

    @abstractmethod
    def random_weights(self, rng: np.random.Generator) -> np.ndarray:
        """A ground-truth weight vector (d,), unit norm."""

    @abstractmethod
    def sample_trajectories(self, state: Any, n: int, rng: np.random.Generator) -> TrajectorySet:
        """N trajectories from ``state`` with uniformly random controls."""

    @abstractmethod
    def optimal_trajectory(self, state: Any, w: np.ndarray, rng: np.random.Generator) -> Trajectory:
        """The trajectory from ``state`` maximising ``phi . w``."""

    @abstractmethod
    def least_optimal_trajectory(self, state: Any, w: np.ndarray, rng: np.random.Generator) -> Trajectory:
        """The trajectory from ``state`` minimising ``phi . w``."""

    @abstractmethod
    def distance(self, trajectories: TrajectorySet, reference: Trajectory) -> np.ndarray:
        """Distance (N,) of each trajectory to ``reference`` (used by corrections, Eq. 71)."""

    @property
    def interactions(self) -> tuple[str, ...]:
        """The names of the interaction types this domain offers by default (INQUIRE asks
        them all), in registry order: every registered type that is offered by default
        (:attr:`InteractionType.offered_by_default`) among :attr:`supported_interactions`."""
        return tuple(name for name in self.supported_interactions if INTERACTIONS.get(name).offered_by_default)

    @property
    def supported_interactions(self) -> tuple[str, ...]:
        """The names of every interaction type this domain can be asked, in registry order:
        every registered type that it does not exclude (``excluded_interactions``) and that
        accepts it (:meth:`InteractionType.applies_to`)."""
        return tuple(
            name
            for name in INTERACTIONS
            if name not in self.excluded_interactions and INTERACTIONS.get(name).applies_to(self)
        )

    def neighbours(
        self, trajectory: Trajectory, n: int, rng: np.random.Generator, *, scale: float = 0.1
    ) -> TrajectorySet:
        """``n`` trajectories from the same state near ``trajectory`` (its controls perturbed by
        ``scale`` of their range): alternatives of the trajectory's own quality, against which a
        learner can compare a near-optimal demonstration.  Optional: a domain without it
        cannot serve the ``demonstration_contrast="neighbours"`` learner."""
        raise ConfigurationError(f"{self.name} cannot perturb trajectories (it has no neighbours())")

    def check_weights(self, w: np.ndarray) -> np.ndarray:
        """``w`` as a finite float array of shape (d,), or a :class:`ShapeError`."""
        w = np.asarray(w, dtype=float)
        if w.shape != (self.dim,) or not np.all(np.isfinite(w)):
            raise ShapeError(f"{self.name} weights must be finite with shape ({self.dim},), got {w.shape=}")
        return w

    def render(self, trajectory: Trajectory, *, w: np.ndarray | None = None, ax: Any = None) -> Any:
        """A matplotlib figure showing ``trajectory`` to a person (``w``: optional
        weights to annotate the reward).  Returns the figure."""
        raise NotImplementedError(f"{self.name} cannot draw trajectories yet")

    def describe_state(self, state: Any) -> float | None:
        """One number that characterises a query state (:attr:`state_description`, e.g. its
        distance to the goal), for figures of the states an agent chooses; None if the domain says nothing."""
        return None

    def check_sample_count(self, n: int) -> None:
        positive_int("the number of sampled trajectories N", n, 2)


DOMAINS: Registry[type[Domain]] = Registry("domain", group="inquire_opt.domains", coerce=subclass_of(Domain))
DOMAINS.register("parameter-estimation", "inquire_opt.domains.parameter_estimation:ParameterEstimation")
DOMAINS.register("lds", "inquire_opt.domains.lds:LinearDynamicalSystem")
DOMAINS.register("lander", "inquire_opt.domains.lander:LunarLanderDomain")
DOMAINS.register("pizza", "inquire_opt.domains.pizza:PizzaArrangement")
DOMAINS.register("gymnasium", "inquire_opt.domains.gymnasium:GymnasiumDomain")


def make_domain(domain: str | Domain, **options: Any) -> Domain:
    """A domain instance from a registered name (with options) or an instance."""
    if isinstance(domain, Domain):
        if options:
            raise ConfigurationError("pass options either to the domain instance or by name, not both")
        return domain
    cls = DOMAINS.get(domain)
    check_options(f"domain {domain!r}", options_schema(cls), options)  # known keys, kinds, ranges: before any work
    return cls(**options)
