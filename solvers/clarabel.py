"""Maximum likelihood over the unit *ball* by cvxpy with the Clarabel interior-point solver.

Replacing the sphere ``||w|| = 1`` by the ball ``||w|| <= 1`` makes the problem

    maximise  sum_k [ beta phi(c+_k).w - log_sum_exp(beta P[c+_k u c-_k] w) ]   s.t.  ||w|| <= 1

convex when every c+ is a single trajectory.  If its solution lies on the
sphere it is the *certified* global optimum of the sphere problem (the ball
contains the sphere); if it lies inside -- typical for noisy, conflicting
feedback, where the likelihood peaks at a smaller scale -- it is not, and the
result says so: status ``optimal_inaccurate``, ``extra["on_sphere"] = False``,
``extra["certified"] = False``, and ``w`` is the normalised ball solution.

Terms with several trajectories in c+ (negative binary feedback) are a
difference of convex functions and not DCP.  With ``set_valued="ccp"`` (the
default) they are handled by the convex-concave procedure: the convex
``log_sum_exp(beta P[c+] w)`` is replaced by its tangent at the current point
(a lower bound, so each step cannot decrease the likelihood), the convex
problem is solved by Clarabel, and this repeats until the point moves less
than ``ccp_tol``; such a result is a stationary point, never certified.  The
procedure is a minorise-maximise method: where the c+ set is large and beta
high its tangent bound is tight only very near the current point, each step
moves little, and it may stop at ``ccp_max_iter`` (status max_iterations,
reported) -- prefer ipopt for binary feedback.  With
``set_valued="refuse"`` such feedback is a clear error instead.

The cvxpy problem is built once per fit, with the linear c+ term as its one
parameter, so the starts and CCP steps of a fit skip recompilation.

A ball optimum at ``w = 0`` (feedback with no preferred direction, for example
two answers that cancel) has no direction to report: that start fails (status
failed, so :func:`~inquire_opt.learning.weight_solvers.check_result` raises a
``SolverError`` naming Clarabel).  An interrupt is raised by Python as soon as
Clarabel returns (it does not catch signals).  From an untrusted configuration,
``clarabel_options`` that print (``verbose``) or name files or paths are refused.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import unit_rows
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.weight_solvers import ShapeCache, SolverResult, SolverStatus, WeightSolver

__all__ = ["Clarabel"]

_STATUS = {
    "optimal": SolverStatus.OPTIMAL,
    "optimal_inaccurate": SolverStatus.OPTIMAL_INACCURATE,
    "infeasible": SolverStatus.INFEASIBLE,
    "infeasible_inaccurate": SolverStatus.INFEASIBLE,
    "unbounded": SolverStatus.FAILED,
    "unbounded_inaccurate": SolverStatus.FAILED,
    "user_limit": SolverStatus.MAX_ITERATIONS,
}


#: a ball solution shorter than this has no direction at all (a constant likelihood: beta = 0, or
#: c+ equal to c-).  The analytic centre of a symmetric conflict comes back at ||w|| ~ 1e-6, not 0:
#: a point on the optimal face, reported as optimal_inaccurate (not certified) like any interior one
_ZERO = 1e-12


class Clarabel(WeightSolver):
    name = "clarabel"
    requires = ("cvxpy", "clarabel")
    install = "cvxpy clarabel"
    options = {
        "set_valued": "ccp",
        "sphere_tol": 1e-6,
        "ccp_tol": 1e-6,
        "ccp_max_iter": 50,
        "cache_size": 16,
        "clarabel_options": {},
    }

    def validate_options(self, config):
        if config["set_valued"] not in ("ccp", "refuse"):
            raise ConfigurationError(
                f"clarabel option set_valued must be 'ccp' or 'refuse', got {config['set_valued']!r}"
            )
        self.require_positive(config, "sphere_tol", "ccp_tol")
        self.require_positive(config, "ccp_max_iter", "cache_size", integer=True)
        if not isinstance(config["clarabel_options"], dict):
            raise ConfigurationError("clarabel option clarabel_options must be a dict of cvxpy/Clarabel solve options")
        self.cache = ShapeCache(config["cache_size"])

    def unsafe_options(self, config):
        """cvxpy/Clarabel solve options that print (``verbose``) or name files, paths or libraries."""
        out = []
        for key, value in dict(config["clarabel_options"]).items():
            k = str(key).lower()
            if any(word in k for word in ("file", "path", "lib", "log")):
                out.append(f"clarabel_options.{key}")
            elif k == "verbose" and value:
                out.append(f"clarabel_options.{key}={value!r}")
        return out

    @property
    def builds(self) -> int:
        """How many cvxpy problems were built."""
        return self.cache.builds

    @property
    def handles_set_valued(self) -> bool:  # type: ignore[override]
        return self.config["set_valued"] == "ccp"

    def _problem(self, feedback: FeedbackSet):
        """The cvxpy problem for this feedback, with the features as constants and
        only the linear c+ term as a parameter (which the CCP steps update).  Feature
        matrices as DPP parameters would let one compiled problem serve every fit
        of a shape, but cvxpy's parameter tensors for them grow with rows x
        parameters: with 1000-row binary items that exhausted 24 GB.  So the cache
        holds the problem of the last few feedback sets (by identity), which serves
        the starts and CCP steps of a fit."""
        key = id(feedback)
        entry = self.cache.get(key, lambda: (feedback, self._build(feedback)))
        if entry[0] is not feedback:  # an id reused after garbage collection
            self.cache = ShapeCache(self.config["cache_size"])
            entry = self.cache.get(key, lambda: (feedback, self._build(feedback)))
        return entry[1]

    def _build(self, feedback: FeedbackSet):
        import cvxpy as cp

        d = feedback.dim
        offsets = feedback.row_offsets  # the rows' log-weights (constants)
        w = cp.Variable(d)
        plus_lin = cp.Parameter(d)  # sum of beta * phi(c+) over singleton items, plus CCP tangents
        objective = plus_lin @ w
        for k in range(feedback.size):
            a, c = int(feedback.bounds[2 * k]), int(feedback.bounds[2 * k + 2])
            objective = objective - cp.log_sum_exp(feedback.beta * feedback.rows[a:c] @ w + offsets[a:c])
        problem = cp.Problem(cp.Maximize(objective), [cp.norm(w, 2) <= 1])
        return problem, w, plus_lin

    def _linear_term(self, feedback: FeedbackSet, at: np.ndarray) -> np.ndarray:
        """Sum over items of the (sub)gradient of the c+ term: beta phi(c+) for a
        singleton, the tangent of log_sum_exp(beta P[c+] w) at ``at`` otherwise."""
        g = np.zeros(feedback.dim)
        offsets = feedback.row_offsets
        for k in range(feedback.size):
            plus, _ = feedback.item(k)
            if len(plus) == 1:
                g += feedback.beta * plus[0]
            else:
                a = int(feedback.bounds[2 * k])
                z = feedback.beta * plus @ at + offsets[a : a + len(plus)]
                p = np.exp(z - z.max())
                g += feedback.beta * (p / p.sum()) @ plus
        return g

    def _solve_from(self, feedback: FeedbackSet, start: np.ndarray):
        problem, w, plus_lin = self._problem(feedback)
        set_valued = bool(np.any(feedback.plus_sizes > 1))
        point = start
        steps = 0
        for steps in range(1, (self.config["ccp_max_iter"] if set_valued else 1) + 1):
            plus_lin.value = self._linear_term(feedback, point)
            try:
                with warnings.catch_warnings():  # cvxpy's inaccuracy warning becomes our status
                    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                    problem.solve(solver="CLARABEL", **{"warm_start": False, **self.config["clarabel_options"]})
            except Exception as exc:  # cvxpy raises SolverError on numerical failure
                return None, SolverStatus.FAILED, steps, f"Clarabel raised {type(exc).__name__}: {exc}"
            status = _STATUS.get(problem.status, SolverStatus.FAILED)
            if status not in (SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE) or w.value is None:
                return None, status, steps, f"Clarabel status {problem.status}"
            if not np.all(np.isfinite(w.value)) or np.linalg.norm(w.value) <= _ZERO:
                return (
                    None,
                    SolverStatus.FAILED,
                    steps,
                    (
                        f"Clarabel's ball optimum is w = 0 (||w|| = {np.linalg.norm(w.value):.2g}): the feedback "
                        "prefers no direction, so no unit-norm estimate follows from it"
                    ),
                )
            moved = np.linalg.norm(w.value - point)
            point = np.array(w.value, dtype=float)
            if not set_valued or moved < self.config["ccp_tol"]:
                return point, status, steps, f"Clarabel status {problem.status}"
        return point, SolverStatus.MAX_ITERATIONS, steps, f"CCP did not settle in {steps} steps"

    def fit(self, feedback: FeedbackSet, starts: np.ndarray, *, tol: float | None = None) -> SolverResult:
        t0 = time.perf_counter()
        starts = unit_rows(np.array(starts, dtype=float, ndmin=2))
        if feedback.size == 0:
            return self.trivial_result(starts, t0)
        self.check_feedback(feedback)
        set_valued = bool(np.any(feedback.plus_sizes > 1))
        # without set-valued terms the problem is convex: one solve serves every start
        runs = [self._solve_from(feedback, s) for s in (starts if set_valued else starts[:1])]
        if not set_valued:
            runs = runs * len(starts)
        ws, statuses, iterations, norms, messages = [], [], [], [], []
        for start, (point, status, steps, message) in zip(starts, runs):
            if point is None:
                point = start
                norms.append(float("nan"))
            else:
                norms.append(float(np.linalg.norm(point)))
            on_sphere = norms[-1] >= 1 - self.config["sphere_tol"]
            if status is SolverStatus.OPTIMAL and not on_sphere:
                status = SolverStatus.OPTIMAL_INACCURATE
                message += f"; the ball optimum lies inside the sphere (||w|| = {norms[-1]:.4f}): not certified"
            ws.append(point)
            statuses.append(status)
            iterations.append(steps)
            messages.append(message)
        w = unit_rows(np.array(ws))
        on_sphere = [n >= 1 - self.config["sphere_tol"] for n in norms]
        status = SolverStatus.worst(statuses)
        return SolverResult(
            w=w,
            status=status,
            log_likelihood=feedback.log_likelihood(w),
            iterations=np.array(iterations),
            time=time.perf_counter() - t0,
            message="; ".join(dict.fromkeys(messages)),
            solver=self.name,
            extra={
                "norm": np.array(norms),
                "on_sphere": np.array(on_sphere),
                "certified": np.array(on_sphere) & (not set_valued),
                "ccp": set_valued,
            },
            start_statuses=tuple(statuses),
        )
