"""The paper's belief: M random starts of fixed-step gradient ascent, stopped early.

After every query the M samples are re-drawn uniformly on the sphere and
ascended with the paper's step until the loose threshold (the step is halved
for a sample whose move would lower its likelihood, never grown: a pure fixed
step oscillates with binary feedback at beta = 20), which leaves
them spread over the region of high likelihood; ``w_hat`` starts from the
normalised mean of the samples (Algorithm 3 reports the mean) and is converged
to the tight threshold (Appendix A.5) by the estimate solver -- by default
gradient ascent with an adaptive step and the same stopping rule, which
reaches it in tens instead of thousands of iterations.

Two presets of step and thresholds:

- ``"reference"`` (default): step 0.005, samples stopped at 0.01, estimate at
  1e-5 -- the values of the original implementation, which produced the
  paper's numbers;
- ``"appendix"``: step 5e-4, thresholds 1e-3 and 1e-6, as Appendix A.5 states.

Both stop samples at the same gradient norm (2); they differ in how far a
fixed step overshoots.  Stopping early is what keeps the samples apart:
converged to the tight threshold they collapse onto one point (the reference
implementation's spread after 20 preferences: 0.28 early-stopped against
0.0016 converged), and information gain with them.
"""

from __future__ import annotations

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import Belief, unit_rows
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.beliefs import BeliefSampler, estimate_belief
from inquire_opt.learning.weight_solvers import check_result, make_solver

from .gradient_ascent import GradientAscent

__all__ = ["RestartSampler", "PRESETS"]

PRESETS = {
    "reference": {"step": 5e-3, "sample_tol": 1e-2, "estimate_tol": 1e-5},
    "appendix": {"step": 5e-4, "sample_tol": 1e-3, "estimate_tol": 1e-6},
}


class RestartSampler(BeliefSampler):
    name = "restarts"
    options = {
        "preset": "reference",
        "step": None,
        "sample_tol": None,
        "estimate_tol": None,
        "max_iter": 100_000,
        "estimate_solver": "gradient-ascent",
        "estimate_options": {},
        "estimate_starts": 4,
        "sample_solver": "gradient-ascent",
        "sample_step_rule": "backtrack",
    }

    def __init__(self, *, trusted: bool = True, **options):
        """``trusted=False``: the options come from a configuration read from a folder, so the
        estimate solver refuses options that name files or change output."""
        super().__init__(**options)
        cfg = self.config
        if cfg["preset"] not in PRESETS:
            raise ConfigurationError(f"unknown restarts preset {cfg['preset']!r}; known: {', '.join(PRESETS)}")
        for key, value in PRESETS[cfg["preset"]].items():
            if cfg[key] is None:
                cfg[key] = value
        for key in ("step", "sample_tol", "estimate_tol"):
            if not (isinstance(cfg[key], (int, float)) and cfg[key] > 0):
                raise ConfigurationError(f"restarts option {key} must be a positive number, got {cfg[key]!r}")
        positive_int("restarts option estimate_starts", cfg["estimate_starts"], 1)
        # another (exact) sample solver from M random starts collapses the belief (kept to show it)
        self.sampler = (
            GradientAscent(
                step=cfg["step"], step_rule=cfg["sample_step_rule"], max_iter=cfg["max_iter"], tol=cfg["sample_tol"]
            )
            if cfg["sample_solver"] == "gradient-ascent"
            else make_solver(cfg["sample_solver"], trusted=trusted)
        )
        estimate_options = dict(cfg["estimate_options"])
        if cfg["estimate_solver"] == "gradient-ascent":
            estimate_options = {
                "step": cfg["step"],
                "step_rule": "adaptive",
                "max_iter": cfg["max_iter"],
                "tol": cfg["estimate_tol"],
                **estimate_options,
            }
        self.estimator = make_solver(cfg["estimate_solver"], trusted=trusted, **estimate_options)

    def update(self, feedback: FeedbackSet, previous: Belief, rng: np.random.Generator) -> Belief:
        m, d = previous.size, previous.dim
        if feedback.size == 0:
            return Belief.uniform(d, m, rng)
        starts = unit_rows(rng.standard_normal((m, d)))
        samples = check_result(self.sampler.fit(feedback, starts), what="belief samples")
        return estimate_belief(
            self.estimator,
            feedback,
            samples.w,
            samples.log_likelihood,
            self.config["estimate_starts"],
            {
                "sample_status": samples.status.value,
                "sample_iterations": int(samples.iterations.max()),
                "sample_time": samples.time,
            },
        )
