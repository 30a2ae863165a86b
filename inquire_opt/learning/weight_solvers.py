"""The weight-solver interface: fit ``max_w l(w)`` on the unit sphere (Eq. 11).

A solver is a small class in the style of cvxpy's solver plugins:

- ``name``; ``requires``, the modules it needs, checked without importing them
  (:meth:`WeightSolver.available`); ``handles_set_valued``, whether it accepts
  feedback whose c+ has more than one trajectory (negative binary feedback);
- ``options``, the accepted options with their defaults: an unknown option is
  an error that names it, bad values are errors too;
- one method, :meth:`WeightSolver.fit`, which runs from S start points and
  returns a :class:`SolverResult` whose native status is mapped onto the shared
  :class:`SolverStatus` set;
- :meth:`WeightSolver.unsafe_options`, the options that name files or change
  output: a solver built with ``trusted=False`` (from a configuration read from
  a folder) refuses them; the user's own call (``trusted=True``) may give them.

:func:`check_result` turns a result's status into the library's policy: a
failure raises :class:`SolverError` naming the solver and what to try, an
inaccurate or unconverged result warns with :class:`SolverWarning`.
Implementations live in the ``solvers`` package and are found by name through
:data:`SOLVERS` (lazy ``"module:attr"`` entries), so importing the core imports
no optimisation backend.
"""

from __future__ import annotations

import enum
import functools
import importlib.util
import time
import warnings
from abc import ABC, abstractmethod
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from inquire_opt._validate import check_option_names, positive_int
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.errors import ConfigurationError, InquireError, SolverError
from inquire_opt.registry import Registry, subclass_of

__all__ = [
    "SolverStatus",
    "SolverResult",
    "SolverWarning",
    "WeightSolver",
    "SOLVERS",
    "make_solver",
    "check_result",
    "check_fit",
    "available_solvers",
    "ShapeCache",
]


class SolverWarning(UserWarning):
    """A fit finished but not to full accuracy (or not converged): the estimate is usable
    with care; the message gives the status."""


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

    @staticmethod
    def worst(statuses: Iterable[SolverStatus]) -> SolverStatus:
        """The least favourable of several starts' statuses (the status of the whole fit)."""
        return max(statuses, key=_STATUS_ORDER.index)


_STATUS_ORDER = list(SolverStatus)  # declaration order: best first


@dataclass(frozen=True, eq=False)
class SolverResult:
    """``w`` (S, d) unit vectors, one per start; ``log_likelihood`` (S,);
    ``iterations`` (S,) per start; ``time`` in seconds.  ``extra`` carries
    solver-specific facts (for example Clarabel's certificate)."""

    w: np.ndarray
    status: SolverStatus
    log_likelihood: np.ndarray
    iterations: np.ndarray
    time: float
    message: str = ""
    solver: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    #: per-start statuses, where the solver knows them (``status`` is the worst)
    start_statuses: tuple[SolverStatus, ...] = ()

    def status_of(self, start: int) -> SolverStatus:
        return self.start_statuses[start] if self.start_statuses else self.status

    @property
    def best_index(self) -> int:
        """The start with the highest log-likelihood among those that converged
        (among all when none did)."""
        ok = [i for i in range(len(self.log_likelihood)) if self.status_of(i).ok]
        pool = ok or list(range(len(self.log_likelihood)))
        return max(pool, key=lambda i: self.log_likelihood[i])

    @property
    def best(self) -> np.ndarray:
        """``w`` of :attr:`best_index`, (d,)."""
        best: np.ndarray = self.w[self.best_index]
        return best


class ShapeCache:
    """A small least-recently-used cache of compiled problems, keyed by problem shape.
    ``builds`` counts the compilations, so the cache's effect is visible."""

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self.builds = 0
        self._items: OrderedDict[Hashable, Any] = OrderedDict()

    def get(self, key: Hashable, build: Callable[[], Any]) -> Any:
        if key in self._items:
            self._items.move_to_end(key)
            return self._items[key]
        value = build()
        self.builds += 1
        self._items[key] = value
        if len(self._items) > self.size:
            self._items.popitem(last=False)
        return value


class WeightSolver(ABC):
    """Maximum-likelihood weights on the unit sphere from S starts."""

    name: ClassVar[str]
    #: option name -> default value; the constructor accepts exactly these
    options: ClassVar[dict[str, Any]] = {}
    #: importable module names the solver needs
    requires: ClassVar[tuple[str, ...]] = ()
    #: pip requirement that provides them
    install: ClassVar[str] = ""
    #: whether feedback with |c+| > 1 (negative binary feedback) is accepted
    handles_set_valued: ClassVar[bool] = True

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "fit" in vars(cls) and not getattr(cls.fit, "__isabstractmethod__", False):
            # every solver's result checked, the solver named on failure
            cls.fit = _checked_fit(cls.fit)  # type: ignore[method-assign]

    def __init__(self, *, trusted: bool = True, **options: Any) -> None:
        check_option_names(f"solver {self.name!r}", options, self.options)
        missing = self.missing_modules()
        if missing:
            raise SolverError(
                f"solver {self.name!r} needs the module(s) {missing}, which are not installed; "
                f"install them with `pip install {self.install or ' '.join(missing)}` or choose another solver "
                f"(--solver gradient-ascent)"
            )
        self.config = {**self.options, **options}
        self.validate_options(self.config)
        self.trusted = bool(trusted)
        unsafe = [] if self.trusted else self.unsafe_options(self.config)
        if unsafe:
            raise ConfigurationError(
                f"solver {self.name!r} refuses the option(s) {', '.join(unsafe)} from a configuration read from a "
                "folder: options that name files or change output are data there, not code paths; "
                "give them in your own call (make_solver(..., trusted=True)) instead"
            )

    @classmethod
    def missing_modules(cls) -> list[str]:
        return [m for m in cls.requires if importlib.util.find_spec(m) is None]

    @classmethod
    def available(cls) -> bool:
        """Whether the modules the solver needs are installed (nothing is imported)."""
        return not cls.missing_modules()

    def validate_options(self, config: dict[str, Any]) -> None:
        """Raise :class:`ConfigurationError` for bad option values."""

    def unsafe_options(self, config: dict[str, Any]) -> list[str]:
        """The options of ``config`` (validated) that name files or libraries or change
        output, as ``name`` or ``name=value`` strings: refused unless trusted."""
        return []

    def require_positive(self, config: dict[str, Any], *keys: str, integer: bool = False) -> None:
        """Raise :class:`ConfigurationError` unless every option in ``keys`` is a
        positive number (a positive integer with ``integer=True``)."""
        for key in keys:
            value = config[key]
            if integer:
                positive_int(f"{self.name} option {key}", value, 1)
                continue
            kinds = (int, float, np.integer, np.floating)
            if isinstance(value, bool) or not isinstance(value, kinds) or not np.isfinite(value) or value <= 0:
                raise ConfigurationError(f"{self.name} option {key} must be a positive number, got {value!r}")

    def trivial_result(self, starts: np.ndarray, t0: float) -> SolverResult:
        """The result for empty feedback: the likelihood is constant, every start optimal."""
        return SolverResult(
            starts,
            SolverStatus.OPTIMAL,
            np.zeros(len(starts)),
            np.zeros(len(starts), int),
            time.perf_counter() - t0,
            "no feedback: every start is optimal",
            self.name,
        )

    def check_feedback(self, feedback: FeedbackSet) -> None:
        """Refuse feedback this solver cannot represent, with a clear error."""
        if not self.handles_set_valued and feedback.size and np.any(feedback.plus_sizes > 1):
            items = np.flatnonzero(feedback.plus_sizes > 1)
            named = len(feedback.interactions) == feedback.size
            kinds = sorted({feedback.interactions[k] for k in items}) if named else []
            raise SolverError(
                f"solver {self.name!r} cannot fit feedback whose c+ holds several trajectories "
                f"({len(items)} item(s){': ' + ', '.join(kinds) if kinds else ''}; negative binary feedback "
                f"does this); choose ipopt or gradient-ascent"
            )

    @abstractmethod
    def fit(self, feedback: FeedbackSet, starts: np.ndarray, *, tol: float | None = None) -> SolverResult:
        """Maximise l over the sphere from each row of ``starts`` (S, d).
        ``tol`` overrides the configured tolerance for this call."""

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.config.items())
        return f"{type(self).__name__}({opts})"


def _checked_fit(fit: Callable[..., SolverResult]) -> Callable[..., SolverResult]:
    """``fit`` whose result is checked (:func:`check_fit`) and whose raw exceptions are a
    :class:`SolverError` naming the solver (the library's own errors and interrupts pass)."""
    if getattr(fit, "_checked", False):
        return fit

    @functools.wraps(fit)
    def checked(
        self: WeightSolver, feedback: FeedbackSet, starts: np.ndarray, *args: Any, **kwargs: Any
    ) -> SolverResult:
        try:
            result = fit(self, feedback, starts, *args, **kwargs)
        except InquireError:
            raise
        except Exception as exc:  # noqa: BLE001 - a failure inside the plugin, named
            raise SolverError(
                " ".join(f"solver {self.name!r} fit() raised {type(exc).__name__}: {exc}".split())
            ) from exc
        return check_fit(result, starts, self.name)

    checked._checked = True  # type: ignore[attr-defined]
    return checked


def check_fit(result: Any, starts: Any, solver: str = "") -> SolverResult:
    """``result`` of a fit from ``starts`` (S, d), or a :class:`SolverError` naming ``solver`` and what
    is wrong: not a :class:`SolverResult` (None), a status that is not a :class:`SolverStatus` (a
    string), ``w`` not of the starts' shape (S, d), ``log_likelihood`` not (S,), or non-finite
    values at a start whose status says it converged."""

    def fail(detail: str) -> SolverError:
        return SolverError(
            f"solver {solver!r} fit() {detail}; a fit returns SolverResult(w (S, d), "
            "status: SolverStatus, log_likelihood (S,), ...)"
        )

    if not isinstance(result, SolverResult):
        raise fail(f"returned {'None' if result is None else 'a ' + type(result).__name__}, expected a SolverResult")
    if not isinstance(result.status, SolverStatus):
        raise fail(f"returned the status {result.status!r} ({type(result.status).__name__}), expected a SolverStatus")
    if not all(isinstance(s, SolverStatus) for s in result.start_statuses):
        raise fail(f"returned start statuses {list(result.start_statuses)!r:.80}, expected SolverStatus values")
    shape = np.shape(starts)
    w, ll = np.asarray(result.w), np.asarray(result.log_likelihood)
    if w.shape != shape:
        raise fail(f"returned w of shape {w.shape} from starts of shape {shape}")
    if ll.shape != shape[:1]:
        raise fail(f"returned log_likelihood of shape {ll.shape} for {shape[0]} start(s)")
    if w.dtype.kind != "f" or ll.dtype.kind != "f":
        raise fail(f"returned w of dtype {w.dtype} and log_likelihood of dtype {ll.dtype}, expected floats")
    for i in range(shape[0]):
        if result.status_of(i).ok and not (np.all(np.isfinite(w[i])) and np.isfinite(ll[i])):
            raise fail(
                f"returned non-finite values at start {i} (log_likelihood {float(ll[i])!r}) with status "
                f"{result.status_of(i).value}"
            )
    return result


SOLVERS: Registry[type[WeightSolver]] = Registry(
    "weight solver", group="inquire_opt.solvers", coerce=subclass_of(WeightSolver)
)
SOLVERS.register("gradient-ascent", "inquire_opt.solvers.gradient_ascent:GradientAscent")
SOLVERS.register("ipopt", "inquire_opt.solvers.ipopt:Ipopt")
SOLVERS.register("clarabel", "inquire_opt.solvers.clarabel:Clarabel")


def make_solver(solver: str | WeightSolver, *, trusted: bool = True, **options: Any) -> WeightSolver:
    """A solver instance from a name (with options) or an instance (no options).
    ``trusted=False``: the options come from a file, and those that name files or
    change output are refused (:meth:`WeightSolver.unsafe_options`)."""
    if isinstance(solver, WeightSolver):
        if options:
            raise ConfigurationError("pass options either to the solver instance or by name, not both")
        return solver
    cls = SOLVERS.get(solver)
    return cls(**options) if trusted else cls(trusted=False, **options)


def available_solvers() -> list[str]:
    """Names of registered solvers whose modules are installed."""
    return [name for name in SOLVERS if SOLVERS.get(name).available()]


def check_result(result: SolverResult, *, what: str = "weight estimate", start: int | None = None) -> SolverResult:
    """Raise on failure, warn on an inaccurate or unconverged result, pass the rest.
    With ``start``, judge only that start (the one whose ``w`` is used)."""
    status = result.status if start is None else result.status_of(start)
    if status in (SolverStatus.FAILED, SolverStatus.INFEASIBLE):
        alternative = "gradient-ascent" if result.solver != "gradient-ascent" else "ipopt"
        raise SolverError(
            f"solver {result.solver!r} failed on the {what} ({status.value}): {result.message}. "
            f"Try --solver {alternative}, or more iterations."
        )
    if status is not SolverStatus.OPTIMAL:
        warnings.warn(
            f"solver {result.solver!r}: {what} is {status.value}: {result.message}", SolverWarning, stacklevel=2
        )
    return result
