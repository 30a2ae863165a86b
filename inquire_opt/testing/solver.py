"""check_solver: the contract of a WeightSolver plugin, against exhaustive and closed-form optima."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.errors import ConfigurationError, SolverError
from inquire_opt.learning.weight_solvers import SolverResult, SolverStatus, WeightSolver, make_solver
from inquire_opt.testing._base import CheckReport, _Broken, _require, _rng, _Rules, _unit

__all__ = ["check_solver"]


def _circle_grid(fs, count: int = 100_000):
    theta = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    w = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    ll = fs.log_likelihood(w)
    k = int(np.argmax(ll))
    return w[k], float(ll[k])


def _angle_deg(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.degrees(math.acos(float(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))))


def check_solver(
    solver_or_name: Any,
    *,
    seed: int = 0,
    angle_tolerance: float = 0.1,
    ll_tolerance: float = 1e-6,
    determinism_tolerance: float = 1e-10,
    **options: Any,
) -> CheckReport:
    """Check a :class:`~inquire_opt.learning.weight_solvers.WeightSolver` (instance, or a
    registered name built with ``options``).

    Rules: an unknown option is refused with an error naming it; empty feedback gives
    an OPTIMAL result that returns the starts; on a consistent 2-D problem the best
    start reaches the exhaustive-grid optimum (log-likelihood within
    ``ll_tolerance``, angle within ``angle_tolerance`` degrees) and on a 3-D problem
    the closed-form optimum; results are unit vectors of shape (S, d) with per-start
    arrays of length S; statuses are members of the shared SolverStatus set;
    feedback with |c+| > 1 is fitted (and, if OPTIMAL, reaches the grid optimum) or
    refused with a SolverError; a fit is deterministic (a second fit from the same
    starts, by the same instance, agrees within ``determinism_tolerance``).
    """
    rules = _Rules("check_solver", solver_or_name)
    with rules.rule("the solver can be built"):
        solver = make_solver(solver_or_name, **options)
        _require(isinstance(solver, WeightSolver), f"{solver!r} is not a WeightSolver")
    _check_unknown_option(rules, solver)
    checks = _Fits(rules, solver, _rng(seed), angle_tolerance, ll_tolerance)
    checks.empty_feedback()
    circle, sets, starts, result = checks.circle()
    checks.closed_form()
    checks.log_weights(sets, starts)
    with rules.rule("a fit is deterministic"):
        again = checks.fit(circle, starts)
        gap = float(np.max(np.abs(again.w - result.w)))
        _require(gap <= determinism_tolerance, f"two fits from the same starts differ by up to {gap:.3g}")
    checks.set_valued(sets, starts)
    return rules.done()


def _check_unknown_option(rules: _Rules, solver: WeightSolver) -> None:
    with rules.rule("an unknown option is refused with an error naming it"):
        try:
            type(solver)(inquire_checker_no_such_option=1)
        except ConfigurationError as exc:
            _require("inquire_checker_no_such_option" in str(exc), f"the error does not name the option: {exc}")
        else:
            raise _Broken("an unknown option was accepted")


class _Fits:
    """The rules that fit the solver to problems drawn, in a fixed order, from one generator ``g``."""

    def __init__(
        self, rules: _Rules, solver: WeightSolver, g: np.random.Generator, angle_tolerance: float, ll_tolerance: float
    ) -> None:
        self.rules, self.solver, self.g = rules, solver, g
        self.angle_tolerance, self.ll_tolerance = angle_tolerance, ll_tolerance

    def fit(self, fs, starts) -> SolverResult:
        """``solver.fit``, its result checked for type, statuses and shapes."""
        rules = self.rules
        result = self.solver.fit(fs, starts)
        _require(isinstance(result, SolverResult), f"fit returned {type(result).__name__}")
        statuses = (result.status, *result.start_statuses)
        with rules.rule("statuses come from the shared SolverStatus set"):
            _require(all(isinstance(s, SolverStatus) for s in statuses), f"statuses {statuses!r}")
            _require(
                not result.start_statuses or len(result.start_statuses) == len(starts),
                f"{len(result.start_statuses)} start statuses for {len(starts)} starts",
            )
        with rules.rule("results are unit vectors of shape (S, d) with per-start arrays of length S"):
            w = np.asarray(result.w, dtype=float)
            _require(w.shape == starts.shape, f"w has shape {w.shape}, expected {starts.shape}")
            norms = np.linalg.norm(w, axis=1)
            _require(np.all(np.isfinite(w)) and np.allclose(norms, 1.0, atol=1e-8), f"norms {norms}")
            _require(
                np.shape(result.log_likelihood) == (len(starts),) and np.shape(result.iterations) == (len(starts),),
                f"log_likelihood {np.shape(result.log_likelihood)}, iterations {np.shape(result.iterations)}",
            )
        return result

    def empty_feedback(self) -> None:
        with self.rules.rule("empty feedback gives an OPTIMAL result returning the starts"):
            starts = _unit(self.g, 2, 3)
            result = self.fit(FeedbackSet.from_sets([], 20.0), starts)
            _require(result.status is SolverStatus.OPTIMAL, f"status {result.status!r}")
            _require(np.allclose(result.w, starts), "w differs from the starts")

    def circle(self) -> tuple[FeedbackSet, list, np.ndarray, SolverResult]:
        """A consistent 2-D problem against its exhaustive-grid optimum: (problem, its sets, starts, fit)."""
        g = self.g
        w_true = _unit(g, 1, 2)[0]
        sets = []
        for _ in range(6):
            a, b = g.standard_normal((2, 2))
            sets.append((a[None], b[None]) if a @ w_true >= b @ w_true else (b[None], a[None]))
        circle = FeedbackSet.from_sets(sets, 3.0)
        starts = _unit(g, 4, 2)
        with self.rules.rule("the optimum of a consistent 2-D problem is reached (exhaustive grid)"):
            w_grid, ll_grid = _circle_grid(circle)
            result = self.fit(circle, starts)
            _require(result.status.ok, f"status {result.status.value}: {result.message}")
            best = result.best
            _require(
                float(circle.log_likelihood(best[None])[0]) >= ll_grid - self.ll_tolerance,
                f"log-likelihood {circle.log_likelihood(best[None])[0]:.9g} < grid optimum {ll_grid:.9g}",
            )
            _require(
                _angle_deg(best, w_grid) <= self.angle_tolerance,
                f"{_angle_deg(best, w_grid):.4g} degrees from the grid optimum",
            )
        return circle, sets, starts, result

    def closed_form(self) -> None:
        g = self.g
        with self.rules.rule("the closed-form optimum of a 3-D problem is reached"):
            u = _unit(g, 1, 3)[0]
            sets3 = []
            for _ in range(5):
                base = g.standard_normal(3)
                sets3.append((base[None], (base - g.uniform(0.2, 1.0) * u)[None]))
            result3 = self.fit(FeedbackSet.from_sets(sets3, 5.0), _unit(g, 3, 3))
            _require(result3.status.ok, f"status {result3.status.value}: {result3.message}")
            _require(
                _angle_deg(result3.best, u) <= self.angle_tolerance, f"{_angle_deg(result3.best, u):.4g} degrees from u"
            )

    def log_weights(self, sets: list, starts: np.ndarray) -> None:
        g = self.g
        with self.rules.rule("log-weighted rows are fitted like repeated rows (weight log 2 = the row twice)"):
            extra = [(g.standard_normal((1, 2)), g.standard_normal((3, 2))) for _ in range(2)]
            weighted = FeedbackSet.from_sets(
                sets + [(p, m, (np.zeros(1), np.array([np.log(2.0), 0.0, 0.0]))) for p, m in extra], 3.0
            )
            repeated = FeedbackSet.from_sets(sets + [(p, np.vstack([m[:1], m])) for p, m in extra], 3.0)
            _require(
                np.allclose(weighted.log_likelihood(starts), repeated.log_likelihood(starts)),
                "FeedbackSet log-weights disagree with repeated rows",
            )
            got, want = self.fit(weighted, starts), self.fit(repeated, starts)
            _require(got.status.ok and want.status.ok, f"statuses {got.status.value}, {want.status.value}")
            _require(
                _angle_deg(got.best, want.best) <= self.angle_tolerance,
                f"{_angle_deg(got.best, want.best):.4g} degrees between the weighted and the repeated fit",
            )

    def set_valued(self, sets: list, starts: np.ndarray) -> None:
        with self.rules.rule("feedback with |c+| > 1 is fitted or refused with a SolverError"):
            set_valued = FeedbackSet.from_sets(
                sets + [(self.g.standard_normal((4, 2)), self.g.standard_normal((1, 2)))], 3.0
            )
            if not self.solver.handles_set_valued:
                try:
                    self.solver.fit(set_valued, starts)
                except SolverError:
                    pass
                else:
                    raise _Broken("handles_set_valued is False but the fit did not raise a SolverError")
            else:
                result = self.fit(set_valued, starts)
                if result.status is SolverStatus.OPTIMAL:
                    _, ll_sv = _circle_grid(set_valued)
                    got = float(set_valued.log_likelihood(result.best[None])[0])
                    _require(
                        got >= ll_sv - max(self.ll_tolerance, 1e-6), f"OPTIMAL but {got:.9g} < grid optimum {ll_sv:.9g}"
                    )
