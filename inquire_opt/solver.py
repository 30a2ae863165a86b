"""The weight-solver interface: fit ``max_w l(w)`` on the unit sphere (Eq. 11).

A solver is a small class with a ``name``, options fixed and validated at
construction (an unknown option is an error naming it), and one method,
:meth:`WeightSolver.fit`, which runs from S start points at once and returns a
:class:`SolverResult` whose status comes from one shared :class:`SolverStatus`
set.  Implementations live in the ``solvers`` package and are found by name
through :data:`SOLVERS` (lazy ``"module:attr"`` entries), so importing the core
imports no optimisation backend.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .errors import ConfigurationError
from .likelihood import FeedbackSet
from .registry import Registry

__all__ = ["SolverStatus", "SolverResult", "WeightSolver", "SOLVERS", "make_solver"]


class SolverStatus(str, enum.Enum):
    """Outcome of a fit, shared by every solver."""

    OPTIMAL = "optimal"  # converged to the stated tolerance from every start
    OPTIMAL_INACCURATE = "optimal_inaccurate"  # converged, but not to full accuracy
    MAX_ITERATIONS = "max_iterations"  # some start hit the iteration limit
    INFEASIBLE = "infeasible"
    FAILED = "failed"

    @property
    def ok(self) -> bool:
        return self in (SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE)


@dataclass(frozen=True, eq=False)
class SolverResult:
    """``w`` (S, d) unit vectors, one per start; ``log_likelihood`` (S,);
    ``iterations`` (S,) per start; ``time`` in seconds."""

    w: np.ndarray
    status: SolverStatus
    log_likelihood: np.ndarray
    iterations: np.ndarray
    time: float
    message: str = ""
    solver: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def best(self) -> np.ndarray:
        """The start with the highest log-likelihood, (d,)."""
        return self.w[int(np.argmax(self.log_likelihood))]


class WeightSolver(ABC):
    """Maximum-likelihood weights on the unit sphere from S starts."""

    name: ClassVar[str]
    #: option name -> default value; the constructor accepts exactly these
    options: ClassVar[dict[str, Any]] = {}

    def __init__(self, **options: Any) -> None:
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            known = ", ".join(sorted(self.options)) or "none"
            raise ConfigurationError(f"unknown option(s) {unknown} for solver {self.name!r}; known options: {known}")
        self.config = {**self.options, **options}
        self.validate_options(self.config)

    def validate_options(self, config: dict[str, Any]) -> None:
        """Raise :class:`ConfigurationError` for bad option values."""

    @abstractmethod
    def fit(self, feedback: FeedbackSet, starts: np.ndarray, *, tol: float | None = None) -> SolverResult:
        """Maximise l over the sphere from each row of ``starts`` (S, d).
        ``tol`` overrides the configured tolerance for this call."""

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.config.items())
        return f"{type(self).__name__}({opts})"


SOLVERS: Registry[type] = Registry("weight solver")
SOLVERS.register("gradient-ascent", "solvers.gradient_ascent:GradientAscent")


def make_solver(solver: "str | WeightSolver", **options: Any) -> WeightSolver:
    """A solver instance from a name (with options) or an instance (no options)."""
    if isinstance(solver, WeightSolver):
        if options:
            raise ConfigurationError("pass options either to the solver instance or by name, not both")
        return solver
    return SOLVERS.get(solver)(**options)
