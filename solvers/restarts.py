"""The paper's belief: M random starts of a weight solver, stopped early.

After every query the M samples are re-drawn uniformly on the sphere and
ascended until the loose threshold (Appendix A.5: 1e-3 at step 5e-4), which
keeps them spread over the region of high likelihood; ``w_hat`` is the
normalised mean of the samples, then converged to the tight threshold (1e-6)
(Algorithm 3 reports the mean; A.5 converges it fully).  Stopping early is what
keeps the samples apart: converged to the tight threshold they collapse onto
one point (the reference implementation's spread after 20 preferences: 0.28
early-stopped against 0.0016 converged), and information gain with them.
"""

from __future__ import annotations

import numpy as np

from inquire_opt.belief import BeliefSampler
from inquire_opt.errors import ConfigurationError
from inquire_opt.likelihood import FeedbackSet
from inquire_opt.solver import WeightSolver, make_solver
from inquire_opt.types import Belief, unit_rows

__all__ = ["RestartSampler"]


class RestartSampler(BeliefSampler):
    name = "restarts"
    options = {"solver": "gradient-ascent", "solver_options": {}, "sample_tol": 1e-3, "estimate_tol": 1e-6}

    def __init__(self, **options):
        super().__init__(**options)
        if not (self.config["sample_tol"] > 0 and self.config["estimate_tol"] > 0):
            raise ConfigurationError(f"restarts tolerances must be positive, got {self.config}")
        solver = self.config["solver"]
        self.solver: WeightSolver = (
            solver if isinstance(solver, WeightSolver) else make_solver(solver, **self.config["solver_options"])
        )

    def update(self, feedback: FeedbackSet, previous: Belief, rng: np.random.Generator) -> Belief:
        m, d = previous.size, previous.dim
        starts = unit_rows(rng.standard_normal((m, d)))
        if feedback.size == 0:
            return Belief.uniform(d, m, rng)
        samples = self.solver.fit(feedback, starts, tol=self.config["sample_tol"])
        mean = samples.w.mean(axis=0)
        start = mean if np.linalg.norm(mean) > 1e-9 else samples.best
        estimate = self.solver.fit(feedback, start[None, :], tol=self.config["estimate_tol"])
        return Belief(
            omega=samples.w,
            w_hat=estimate.w[0],
            info={
                "solver": self.solver.name,
                "sample_status": samples.status.value,
                "estimate_status": estimate.status.value,
                "estimate_message": estimate.message,
                "sample_iterations": int(samples.iterations.max()),
                "estimate_iterations": int(estimate.iterations.max()),
                "log_likelihood": float(estimate.log_likelihood[0]),
                "spread": float(np.mean(np.linalg.norm(samples.w - mean, axis=1))),
                "time": samples.time + estimate.time,
            },
        )
