"""A posterior belief: random-walk Metropolis on the unit sphere.

The target is the posterior of ``w`` under a uniform prior on the sphere and
the learner's own likelihood (Eq. 11 at its beta): ``p(w | F) ~ exp(l(w))``.
Each of the M chains proposes ``w' = (w + s xi) / ||w + s xi||`` with
``xi ~ N(0, I)``; the proposal density depends only on the angle between w
and w', so it is symmetric and the acceptance probability is
``min(1, exp(l(w') - l(w)))``.  All chains move at once (one likelihood
evaluation per step for all M).

Chains are warm-started from the previous belief's samples, which are already
close to the new posterior (one more feedback item changes it a little).  The
step ``s`` is tuned during ``tune`` steps toward the acceptance rate
``target_accept`` (scaled by ``exp(rate - target)`` every ``window`` steps),
carried over from the previous update, and then frozen for ``draws`` steps, so
the kept samples come from a fixed, valid kernel.  The acceptance rate of the
frozen phase is reported in ``belief.info``.  ``w_hat`` is fitted by the
estimate solver from the sample mean and the most likely samples.

Unlike M exact MLE solves, which all land on one point, these samples keep
the posterior's spread, so information gain does not collapse.
"""

from __future__ import annotations

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import Belief, unit_rows
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.beliefs import BeliefSampler, estimate_belief
from inquire_opt.learning.weight_solvers import make_solver

__all__ = ["MetropolisSampler"]


class MetropolisSampler(BeliefSampler):
    name = "metropolis"
    options = {
        "tune": 60,
        "draws": 40,
        "window": 10,
        "initial_scale": 0.3,
        "target_accept": 0.3,
        "estimate_solver": "gradient-ascent",
        "estimate_options": {},
        "estimate_starts": 4,
    }

    def __init__(self, *, trusted: bool = True, **options):
        """``trusted=False``: the options come from a configuration read from a folder, so the
        estimate solver refuses options that name files or change output."""
        super().__init__(**options)
        cfg = self.config
        for key in ("tune", "draws", "window", "estimate_starts"):
            positive_int(f"metropolis option {key}", cfg[key], 0 if key == "tune" else 1)
        if not 0 < cfg["target_accept"] < 1:
            raise ConfigurationError(f"metropolis target_accept must lie in (0, 1), got {cfg['target_accept']}")
        if not cfg["initial_scale"] > 0:
            raise ConfigurationError(f"metropolis initial_scale must be positive, got {cfg['initial_scale']}")
        estimate_options = dict(cfg["estimate_options"])
        if cfg["estimate_solver"] == "gradient-ascent":
            estimate_options = {"step_rule": "adaptive", "step": 5e-3, "tol": 1e-5, **estimate_options}
        self.estimator = make_solver(cfg["estimate_solver"], trusted=trusted, **estimate_options)

    def update(self, feedback: FeedbackSet, previous: Belief, rng: np.random.Generator) -> Belief:
        m, d = previous.size, previous.dim
        if feedback.size == 0:
            return Belief.uniform(d, m, rng)
        cfg = self.config
        w = np.array(previous.omega, dtype=float)
        ll = feedback.log_likelihood(w)
        scale = float(previous.info.get("scale", cfg["initial_scale"]))
        accepted_window = 0
        accepted_draws = 0
        for step in range(cfg["tune"] + cfg["draws"]):
            proposal = unit_rows(w + scale * rng.standard_normal((m, d)))
            ll_new = feedback.log_likelihood(proposal)
            accept = np.log(rng.random(m)) < ll_new - ll
            w[accept], ll[accept] = proposal[accept], ll_new[accept]
            if step < cfg["tune"]:
                accepted_window += int(accept.sum())
                if (step + 1) % cfg["window"] == 0:
                    rate = accepted_window / (cfg["window"] * m)
                    scale = float(np.clip(scale * np.exp(rate - cfg["target_accept"]), 1e-4, 2.0))
                    accepted_window = 0
            else:
                accepted_draws += int(accept.sum())
        rate = accepted_draws / (cfg["draws"] * m)
        return estimate_belief(
            self.estimator,
            feedback,
            w,
            ll,
            cfg["estimate_starts"],
            {"scale": scale, "acceptance_rate": rate, "sample_status": "metropolis"},
        )
