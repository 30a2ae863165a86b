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

from inquire_opt._validate import check_option_names
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import Belief
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.weight_solvers import WeightSolver, check_result
from inquire_opt.registry import Registry, subclass_of

__all__ = ["BeliefSampler", "BELIEFS", "make_belief_sampler", "estimate_belief"]


class BeliefSampler(ABC):
    """Turns the feedback so far into a new :class:`Belief` of ``size`` samples."""

    name: ClassVar[str]
    options: ClassVar[dict[str, Any]] = {}

    def __init__(self, *, trusted: bool = True, **options: Any) -> None:
        """``trusted=False``: the options come from a configuration read from a folder; a
        sampler that builds weight solvers passes it on, so they refuse options that name
        files or change output."""
        check_option_names(f"belief sampler {self.name!r}", options, self.options)
        self.trusted = bool(trusted)
        self.config = {**self.options, **options}

    @abstractmethod
    def update(self, feedback: FeedbackSet, previous: Belief, rng: np.random.Generator) -> Belief:
        """The belief after ``feedback`` (all items so far), given the previous belief."""


BELIEFS: Registry[type[BeliefSampler]] = Registry(
    "belief sampler", group="inquire_opt.beliefs", coerce=subclass_of(BeliefSampler)
)
BELIEFS.register("restarts", "inquire_opt.solvers.restarts:RestartSampler")
BELIEFS.register("metropolis", "inquire_opt.solvers.metropolis:MetropolisSampler")


def make_belief_sampler(sampler: str | BeliefSampler, *, trusted: bool = True, **options: Any) -> BeliefSampler:
    if isinstance(sampler, BeliefSampler):
        if options:
            raise ConfigurationError("pass options either to the sampler instance or by name, not both")
        return sampler
    cls = BELIEFS.get(sampler)
    return cls(**options) if trusted else cls(trusted=False, **options)


def estimate_belief(
    estimator: WeightSolver,
    feedback: FeedbackSet,
    omega: np.ndarray,
    sample_ll: np.ndarray,
    n_starts: int,
    info: dict[str, Any],
) -> Belief:
    """The belief with samples ``omega`` and ``w_hat`` fitted by ``estimator`` from the
    normalised sample mean and the ``n_starts - 1`` most likely samples; the best
    converged fit is kept.  Its status is recorded as ``"stalled"`` when it
    converged without a single iteration (a flat likelihood at its start, not a
    found optimum), and its own iteration count is recorded.  If that fit failed it raises, if it is inaccurate it warns
    (other starts that did not converge do not matter: their points are not used)."""
    mean = omega.mean(axis=0)
    starts = [mean] if np.linalg.norm(mean) > 1e-9 else []
    starts += list(omega[np.argsort(-sample_ll)[: max(0, n_starts - len(starts))]])
    estimate = estimator.fit(feedback, np.array(starts))
    best = estimate.best_index
    check_result(estimate, start=best)
    iterations = int(estimate.iterations[best])
    status = estimate.status_of(best).value
    if feedback.size and iterations == 0 and estimate.status_of(best).ok:
        status = "stalled"  # converged at its start: a flat likelihood there, not a found optimum
    return Belief(
        omega=omega,
        w_hat=estimate.w[best],
        info={
            **info,
            "estimate_solver": estimator.name,
            "estimate_status": status,
            "estimate_message": estimate.message,
            "estimate_iterations": iterations,
            "estimate_time": estimate.time,
            "log_likelihood": float(estimate.log_likelihood[best]),
        },
    )
