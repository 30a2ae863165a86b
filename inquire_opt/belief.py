"""The belief-sampler interface: from feedback to ``Omega`` (M samples) and ``w_hat``.

Two different things come out of an update and they stay separate: ``w_hat``,
the maximum-likelihood estimate reported after each query, and ``Omega``,
samples standing for the distribution over ``w`` that query selection needs.
Solving the MLE exactly from M random starts does *not* give samples: all M
land on one point, every gain becomes zero and learning stops.  Samplers are
found by name through :data:`BELIEFS`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from .errors import ConfigurationError
from .likelihood import FeedbackSet
from .registry import Registry
from .types import Belief

__all__ = ["BeliefSampler", "BELIEFS", "make_belief_sampler"]


class BeliefSampler(ABC):
    """Turns the feedback so far into a new :class:`Belief` of ``size`` samples."""

    name: ClassVar[str]
    options: ClassVar[dict[str, Any]] = {}

    def __init__(self, **options: Any) -> None:
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            known = ", ".join(sorted(self.options)) or "none"
            raise ConfigurationError(f"unknown option(s) {unknown} for belief sampler {self.name!r}; known: {known}")
        self.config = {**self.options, **options}

    @abstractmethod
    def update(self, feedback: FeedbackSet, previous: Belief, rng: np.random.Generator) -> Belief:
        """The belief after ``feedback`` (all items so far), given the previous belief."""


BELIEFS: Registry[type] = Registry("belief sampler")
BELIEFS.register("restarts", "solvers.restarts:RestartSampler")


def make_belief_sampler(sampler: "str | BeliefSampler", **options: Any) -> BeliefSampler:
    if isinstance(sampler, BeliefSampler):
        if options:
            raise ConfigurationError("pass options either to the sampler instance or by name, not both")
        return sampler
    return BELIEFS.get(sampler)(**options)
