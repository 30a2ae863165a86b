"""Maximum likelihood on the sphere by CasADi's ``nlpsol`` with IPOPT.

The problem is posed exactly:

    minimise  -sum_k [ logsumexp(beta P[c+_k] w) - logsumexp(beta P[c+_k u c-_k] w) ]
    subject to  w . w = 1,

with CasADi's stable ``logsumexp`` and the exact Hessian (second-order, so the
flat likelihoods of consistent feedback, where gradient ascent crawls, take a
handful of Newton steps).  The sphere makes the problem non-convex when
feedback conflicts, so every start given to :meth:`Ipopt.fit` is solved and
all are returned (``result.best`` is the highest likelihood).

The NLP is built once per problem *shape* -- the feature dimension and the
segment structure of the feedback -- with the features and beta as
parameters, and kept in a small cache, so every start, and every later fit
with the same structure (another run asking the same sequence of types),
reuses the compiled solver.  IPOPT's banner and iteration output are silenced.

An interrupt (Ctrl-C) during a solve raises ``KeyboardInterrupt``
(:func:`~inquire_opt.solvers.trajectory.solve_ipopt`), never a failed start.  From an
untrusted configuration (``trusted=False``: one read from a folder) IPOPT options
that name files or libraries, or that print, are refused (:meth:`Ipopt.unsafe_options`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import unit_rows
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.weight_solvers import ShapeCache, SolverResult, SolverStatus, WeightSolver
from inquire_opt.solvers.trajectory import solve_ipopt

__all__ = ["Ipopt"]

#: IPOPT's return_status -> the shared status set
_STATUS = {
    "Solve_Succeeded": SolverStatus.OPTIMAL,
    "Solved_To_Acceptable_Level": SolverStatus.OPTIMAL_INACCURATE,
    "Feasible_Point_Found": SolverStatus.OPTIMAL_INACCURATE,
    "Maximum_Iterations_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Maximum_WallTime_Exceeded": SolverStatus.MAX_ITERATIONS,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
}


#: IPOPT options that print (print_level above the silent 0 is checked by value)
_PRINTING = {
    "print_user_options",
    "print_options_documentation",
    "print_info_string",
    "print_timing_statistics",
    "print_advanced_options",
    "print_frequency_iter",
    "print_frequency_time",
    "print_options_mode",
    "file_print_level",
    "file_append",
}


class Ipopt(WeightSolver):
    name = "ipopt"
    requires = ("casadi",)
    install = "casadi"
    options = {"tol": 1e-10, "max_iter": 200, "cache_size": 32, "ipopt_options": {}}

    def unsafe_options(self, config):
        """IPOPT options that name a file or library (``output_file``, ``option_file_name``,
        ``hsllib``, ...) or change output (``print_level`` > 0, ``sb`` other than "yes",
        ``print_*``, ``file_print_level``, derivative tests)."""
        out = []
        for key, value in dict(config["ipopt_options"]).items():
            name = f"ipopt_options.{key}"
            k = str(key).lower()
            if "file" in k or k.endswith("lib") or "path" in k or k in _PRINTING:
                out.append(name)
            elif k == "print_level" and not (isinstance(value, int) and not isinstance(value, bool) and value <= 0):
                out.append(f"{name}={value!r} (above the silent 0)")
            elif k == "sb" and value != "yes":
                out.append(f"{name}={value!r}")
            elif k == "derivative_test" and value != "none":
                out.append(f"{name}={value!r} (prints)")
        return out

    def validate_options(self, config):
        self.require_positive(config, "tol")
        self.require_positive(config, "max_iter", "cache_size", integer=True)
        if not isinstance(config["ipopt_options"], dict):
            raise ConfigurationError("ipopt option ipopt_options must be a dict of IPOPT options")
        if config["ipopt_options"] and self.available():
            _check_ipopt_options(config["ipopt_options"])
        self.cache = ShapeCache(config["cache_size"])

    @property
    def builds(self) -> int:
        """How many NLPs were compiled."""
        return self.cache.builds

    def _solver(self, feedback: FeedbackSet, tol: float):
        key = (feedback.dim, tuple(int(b) for b in feedback.bounds), tol)
        return self.cache.get(key, lambda: self._build(feedback, tol))

    def _build(self, feedback: FeedbackSet, tol: float):
        import casadi as ca

        d, n_rows = feedback.dim, int(feedback.bounds[-1])
        w = ca.MX.sym("w", d)
        p = ca.MX.sym("p", n_rows * d + 1 + n_rows)
        rows = ca.reshape(p[: n_rows * d], n_rows, d)  # column-major: pass rows.T.ravel()
        beta = p[n_rows * d]
        z = beta * ca.mtimes(rows, w) + p[n_rows * d + 1 :]  # the rows' log-weights
        bounds = feedback.bounds
        terms = []
        for k in range(feedback.size):
            a, b, c = (int(x) for x in bounds[2 * k : 2 * k + 3])
            plus = z[a] if b - a == 1 else ca.logsumexp(z[a:b])
            terms.append(plus - ca.logsumexp(z[a:c]))
        objective = -ca.sum1(ca.vertcat(*terms))
        opts: dict[str, Any] = {
            "print_time": False,
            "error_on_fail": False,
            "ipopt": {
                "print_level": 0,
                "sb": "yes",
                "tol": tol,
                "max_iter": int(self.config["max_iter"]),
                "hessian_approximation": "exact",
                **self.config["ipopt_options"],
            },
        }
        return ca.nlpsol("inquire_mle", "ipopt", {"x": w, "p": p, "f": objective, "g": ca.dot(w, w)}, opts)

    def fit(self, feedback: FeedbackSet, starts: np.ndarray, *, tol: float | None = None) -> SolverResult:
        t0 = time.perf_counter()
        starts = unit_rows(np.array(starts, dtype=float, ndmin=2))
        if feedback.size == 0:
            return self.trivial_result(starts, t0)
        tol = float(self.config["tol"] if tol is None else tol)
        solver = self._solver(feedback, tol)
        params = np.concatenate([feedback.rows.T.ravel(), [feedback.beta], feedback.row_offsets])
        ws, statuses, iterations, native = [], [], [], []
        for start in starts:
            sol, code = solve_ipopt(solver, x0=start, p=params, lbg=1.0, ubg=1.0)
            stats = solver.stats()
            native.append(code)
            statuses.append(_STATUS.get(code, SolverStatus.FAILED))
            iterations.append(int(stats.get("iter_count", 0)))
            w = np.asarray(sol["x"], dtype=float).ravel()
            ws.append(w if np.all(np.isfinite(w)) and np.linalg.norm(w) > 0 else start)
        w = unit_rows(np.array(ws))
        status = SolverStatus.worst(statuses)
        counts = {c: native.count(c) for c in dict.fromkeys(native)}
        message = "IPOPT: " + ", ".join(f"{c} x{n}" for c, n in counts.items())
        return SolverResult(
            w=w,
            status=status,
            log_likelihood=feedback.log_likelihood(w),
            iterations=np.array(iterations),
            time=time.perf_counter() - t0,
            message=message,
            solver=self.name,
            extra={"native_status": native},
            start_statuses=tuple(statuses),
        )


def _check_ipopt_options(options: dict) -> None:
    """A :class:`ConfigurationError` naming the IPOPT option that IPOPT does not know or whose value
    has the wrong type, found by building (not solving) a one-variable problem with ``options``
    (a few milliseconds), so a bad option fails before any work, not inside the first fit."""
    import casadi as ca

    for key in options:
        if not isinstance(key, str):
            raise ConfigurationError(f"ipopt option ipopt_options: option names are strings, got {key!r}")
    x = ca.MX.sym("x")
    silent: dict[str, Any] = {"print_level": 0, "sb": "yes"}
    for key, value in options.items():
        try:
            ca.nlpsol("check", "ipopt", {"x": x, "f": x**2}, {"ipopt": {**silent, key: value}, "print_time": False})
        except RuntimeError as exc:
            last = str(exc).strip().splitlines()[-1] if str(exc).strip() else ""
            why = (
                "IPOPT has no such option"
                if "No such IPOPT option" in last
                else f"a value of the wrong type for it ({last.split(':')[-1].strip() or 'refused'})"
            )
            raise ConfigurationError(
                f"ipopt option ipopt_options.{key}={value!r:.40}: {why}; see IPOPT's list of "
                "options (https://coin-or.github.io/Ipopt/OPTIONS.html)"
            ) from None
