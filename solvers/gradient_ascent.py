"""Projected gradient ascent on the unit sphere, batched over all starts.

Each iteration takes ``w <- (w + a g) / ||w + a g||`` for every still-active
start at once (one matrix product for all of them).  A start stops when the
step the paper's fixed step size would take is below ``tol``:
``step * ||P_w g|| < tol`` with ``P_w g = g - (g.w) w`` the gradient's
component tangent to the sphere.  ``step_rule`` chooses the step ``a``:

- ``"fixed"``: always ``step`` (the paper's method; Appendix A.5: 5e-4, with
  thresholds 1e-3 for belief samples and 1e-6 for the estimate; the original
  code used 0.005, 0.01 and 1e-5, the same stopping gradient norms).  Where
  the curvature exceeds ~2/step it oscillates and never stops (seen with 20
  binary answers at beta = 20 and step 0.005: 92 of 100 starts ran to the
  iteration limit);
- ``"backtrack"``: ``step`` at most, halved for a start whenever its move would
  lower the likelihood (the move is then not taken), so it cannot oscillate
  and never steps further than the paper;
- ``"adaptive"`` (the default): as backtrack, and grown by 1.5 after every
  ascent, so flat likelihoods (consistent corrections) converge in tens of
  iterations instead of ~10^4.

The stopping rule is the same for all three.
"""

from __future__ import annotations

import time

import numpy as np

from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import unit_rows
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.weight_solvers import SolverResult, SolverStatus, WeightSolver

__all__ = ["GradientAscent"]


def _tangent_norm(w: np.ndarray, g: np.ndarray) -> np.ndarray:
    return np.linalg.norm(g - np.sum(g * w, axis=1, keepdims=True) * w, axis=1)


class GradientAscent(WeightSolver):
    name = "gradient-ascent"
    options = {"step": 5e-4, "tol": 1e-6, "max_iter": 100_000, "step_rule": "adaptive", "max_step": 10.0}
    STEP_RULES = ("fixed", "backtrack", "adaptive")

    def validate_options(self, config):
        self.require_positive(config, "step", "tol", "max_step")
        self.require_positive(config, "max_iter", integer=True)
        if config["step_rule"] not in self.STEP_RULES:
            raise ConfigurationError(
                f"gradient-ascent option step_rule must be one of {', '.join(self.STEP_RULES)}, got {config['step_rule']!r}"
            )

    def fit(self, feedback: FeedbackSet, starts: np.ndarray, *, tol: float | None = None) -> SolverResult:
        t0 = time.perf_counter()
        cfg = self.config
        tol = cfg["tol"] if tol is None else float(tol)
        step0, max_iter = float(cfg["step"]), int(cfg["max_iter"])
        w = unit_rows(np.array(starts, dtype=float, ndmin=2))
        s = w.shape[0]
        iterations = np.zeros(s, dtype=np.int64)
        ll, g = feedback.log_likelihood_and_gradient(w)
        active = step0 * _tangent_norm(w, g) >= tol
        rate = np.full(s, step0)
        stalled = np.zeros(s, dtype=bool)
        for _ in range(max_iter):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            iterations[idx] += 1
            cand = unit_rows(w[idx] + rate[idx, None] * g[idx])
            ll_c, g_c = feedback.log_likelihood_and_gradient(cand)
            if cfg["step_rule"] != "fixed":
                up = ll_c >= ll[idx]
                moved, stuck = _adapt_steps(rate, idx, up, cfg["step_rule"] == "adaptive", cfg["max_step"], step0)
                w[moved], ll[moved], g[moved] = cand[up], ll_c[up], g_c[up]
                active[stuck] = False
                stalled[stuck] = True
            else:
                w[idx], ll[idx], g[idx] = cand, ll_c, g_c
                moved = idx
            active[moved] = step0 * _tangent_norm(w[moved], g[moved]) >= tol
        status, message = _outcome(active, stalled, tol, max_iter)
        per_start = tuple(
            SolverStatus.MAX_ITERATIONS if a else SolverStatus.OPTIMAL_INACCURATE if st else SolverStatus.OPTIMAL
            for a, st in zip(active, stalled)
        )
        return SolverResult(
            w=w,
            status=status,
            log_likelihood=ll,
            iterations=iterations,
            time=time.perf_counter() - t0,
            message=message,
            solver=self.name,
            start_statuses=per_start,
        )


def _adapt_steps(
    rate: np.ndarray, idx: np.ndarray, up: np.ndarray, grow: bool, max_step: float, step0: float
) -> tuple[np.ndarray, np.ndarray]:
    """The backtracking step rule on the starts ``idx`` whose moves raised the likelihood where ``up``:
    their steps grow by 1.5 (to ``max_step``) when ``grow`` (the adaptive rule), the others' halve, in
    ``rate`` in place.  Returns (the starts that move, the starts stuck: a step shrunk below
    ``step0 * 1e-8``, far below the paper's, makes no progress)."""
    acc, rej = idx[up], idx[~up]
    if grow:
        rate[acc] = np.minimum(rate[acc] * 1.5, max_step)
    rate[rej] *= 0.5
    return acc, rej[rate[rej] < step0 * 1e-8]


def _outcome(active: np.ndarray, stalled: np.ndarray, tol: float, max_iter: int) -> tuple[SolverStatus, str]:
    """The fit's status and message from the starts still active (out of iterations) and stalled."""
    s = len(active)
    unconverged = int(np.count_nonzero(active))
    if unconverged:
        return (
            SolverStatus.MAX_ITERATIONS,
            f"{unconverged} of {s} starts did not reach tol={tol:g} in max_iter={max_iter} iterations",
        )
    if stalled.any():
        return (
            SolverStatus.OPTIMAL_INACCURATE,
            f"{int(stalled.sum())} of {s} starts stopped where no step increased the likelihood "
            f"before reaching tol={tol:g} (at the optimum to machine precision, or on a kink)",
        )
    return SolverStatus.OPTIMAL, f"converged from {s} starts to tol={tol:g}"
