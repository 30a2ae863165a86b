"""check_belief: the contract of a BeliefSampler plugin."""

from __future__ import annotations

from typing import Any

import numpy as np

from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import Belief
from inquire_opt.learning.beliefs import BeliefSampler, make_belief_sampler
from inquire_opt.testing._base import CheckReport, _require, _rng, _Rules, _unit

__all__ = ["check_belief"]


def check_belief(
    sampler_or_name: Any,
    *,
    m: int = 30,
    d: int = 3,
    n_feedback: int = 4,
    beta: float = 20.0,
    seed: int = 0,
    spread_floor: float = 0.02,
    **options: Any,
) -> CheckReport:
    """Check a :class:`~inquire_opt.learning.beliefs.BeliefSampler` (instance, or a
    registered name built with ``options``) on ``n_feedback`` consistent preferences
    between random unit features in dimension ``d`` at ``beta``.

    Rules: ``update`` returns a Belief of the previous size M and dimension d, also
    without feedback; its samples and ``w_hat`` are finite unit vectors; the belief
    does not collapse (``spread`` above ``spread_floor``); it follows the feedback
    (its samples are on average more likely than uniform ones); an update is
    deterministic under a seed.
    """
    rules = _Rules("check_belief", sampler_or_name)
    with rules.rule("the sampler can be built"):
        sampler = make_belief_sampler(sampler_or_name, **options)
        _require(isinstance(sampler, BeliefSampler), f"{sampler!r} is not a BeliefSampler")
    g = _rng(seed)
    w_true = _unit(g, 1, d)[0]
    sets = []
    for _ in range(n_feedback):
        a, b = _unit(g, 2, d)
        sets.append((a[None], b[None]) if a @ w_true >= b @ w_true else (b[None], a[None]))
    fs = FeedbackSet.from_sets(sets, beta)
    prior = Belief.uniform(d, m, _rng(seed + 1))

    def check(belief, what):
        _require(isinstance(belief, Belief), f"{what} returned {type(belief).__name__}")
        _require(belief.omega.shape == (m, d), f"{what}: omega has shape {belief.omega.shape}, expected ({m}, {d})")

    with rules.rule("update without feedback returns a Belief of size M"):
        check(sampler.update(FeedbackSet.from_sets([], beta), prior, _rng(seed)), "update(no feedback)")
    with rules.rule("update returns a Belief of the previous size M and dimension d"):
        belief = sampler.update(fs, prior, _rng(seed))
        check(belief, "update")
    with rules.rule("samples and w_hat are finite unit vectors"):
        for name, x in (("omega", belief.omega), ("w_hat", belief.w_hat[None])):
            _require(np.all(np.isfinite(x)) and np.allclose(np.linalg.norm(x, axis=1), 1.0, atol=1e-9), f"{name} {x}")
    with rules.rule(f"the belief does not collapse (spread > {spread_floor})"):
        _require(belief.spread > spread_floor, f"spread {belief.spread:.3g} after {n_feedback} consistent preferences")
    with rules.rule("the belief follows the feedback"):
        ll_belief = float(fs.log_likelihood(belief.omega).mean())
        ll_prior = float(fs.log_likelihood(prior.omega).mean())
        _require(ll_belief > ll_prior, f"mean log-likelihood of the samples {ll_belief:.4g} <= uniform {ll_prior:.4g}")
    with rules.rule("update is deterministic under a seed"):
        again = sampler.update(fs, prior, _rng(seed))
        _require(
            np.array_equal(again.omega, belief.omega) and np.array_equal(again.w_hat, belief.w_hat),
            "two updates from the same seed differ",
        )
    return rules.done()
