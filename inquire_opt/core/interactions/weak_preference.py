"""Weak preference: a pair, answered "A", "B" or "about equal" (Davidson's tie model).

Written only through the public hooks of :class:`InteractionType`, as a user would: its
oracle, noise models, widget and terminal prompt are the generic defaults.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from inquire_opt._validate import finite_number
from inquire_opt.core.interactions.base import InteractionType
from inquire_opt.core.interactions.preference import PairQueries
from inquire_opt.core.types import Feedback, Query
from inquire_opt.errors import ConfigurationError

__all__ = ["WeakPreference", "davidson_log_probabilities"]


def davidson_log_probabilities(u: np.ndarray, log_nu: float) -> np.ndarray:
    """``log P`` of (first, second, about equal) as (..., 3) from ``u = (R_i - R_j) / 2``:
    ``P = (e^u, e^-u, nu) / (e^u + e^-u + nu)``, computed as ``|u| + log(1 + e^-2|u| + nu e^-|u|)``."""
    a = np.abs(u)
    lse = a + np.log1p(np.exp(-2.0 * a) + np.exp(log_nu - a))
    return np.stack([u - lse, -u - lse, log_nu - lse], axis=-1)


class WeakPreference(PairQueries, InteractionType):
    """Unordered pairs i < j of T (as preferences, ``PairQueries``); the teacher answers 0 (the first, A),
    1 (the second, B) or 2 ("about equal").

    The tie model is Davidson's (R. R. Davidson, "On extending the Bradley-Terry model to
    accommodate ties in paired comparison experiments", JASA 65, 1970):
    ``P(i) = e_i / (e_i + e_j + nu sqrt(e_i e_j))``, ``P(tie) = nu sqrt(e_i e_j) / (...)``
    with ``e = exp(R)`` and ``nu > 0`` the propensity to tie (``tie``, default 2: "about
    equal" has probability 1/2 when the two are equally good).  Since ``sqrt(e_i e_j)`` is the
    ``e`` of the midpoint ``(phi_i + phi_j) / 2``, the implication is a likelihood term of Eq. 11
    over three rows, the midpoint weighted ``nu``: a preference for i gives c+ = {i},
    c- = {j, mid}; a tie gives c+ = {mid}, c- = {i, j}.  Under the generic oracle (the most
    likely answer at the paper's beta) the teacher says "about equal" exactly when
    ``|r_i - r_j| < 2 log(nu) / beta``.
    """

    name = "weak-preference"
    agent_name = "weak-preferences-only"
    label = "comparison with ties"
    query_order = "pairs (i, j), i < j, in numpy.triu_indices(N, 1) order"
    gain_kernel = "inquire_opt.acquisition.weak_preference:weak_preference_kernel"
    volume_kernel = "inquire_opt.acquisition.weak_preference:weak_preference_volume_kernel"
    prompt = "Which of these two does the task better? If you cannot tell them apart, say they are about equal."
    #: beyond the paper: INQUIRE asks it when it is named (``--interactions``), not by default
    offered_by_default = False
    learner_options = {"tie": "tie"}

    def __init__(self, tie: float = 2.0) -> None:
        self.tie = finite_number("the tie propensity nu (tie)", tie, minimum=0.0, strict=True)

    def with_options(self, **kwargs: Any) -> WeakPreference:
        return WeakPreference(**{"tie": self.tie, **kwargs})

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        i, j = np.triu_indices(r.shape[0], 1)
        return np.moveaxis(davidson_log_probabilities(0.5 * (r[i] - r[j]), math.log(self.tie)), -1, 1)

    def query_log_probabilities(self, query: Query, r: np.ndarray) -> np.ndarray:
        i, j = query.index
        return davidson_log_probabilities(0.5 * (r[i] - r[j]), math.log(self.tie)).T

    def n_choices(self, query: Query) -> int:
        return 3

    def _choice(self, feedback: Feedback) -> int:
        c = feedback.answer
        if isinstance(c, (bool, np.bool_)) or c not in (0, 1, 2):
            raise ConfigurationError(f"a {self.name} answer is 0 (A), 1 (B) or 2 (about equal), got {c!r}")
        return int(c)

    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        c = self._choice(feedback)
        phi = feedback.query.trajectories.phi
        mid = 0.5 * (phi[0] + phi[1])
        if c == 2:
            return mid[None, :], phi
        return phi[[c]], np.vstack([phi[1 - c], mid])

    def log_weights(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        log_nu = math.log(self.tie)
        if self._choice(feedback) == 2:
            return np.array([log_nu]), np.zeros(2)
        return np.zeros(1), np.array([0.0, log_nu])

    def choice_labels(self, query: Query) -> list[str]:
        return ["A does it better", "B does it better", "About equal"]

    def __repr__(self) -> str:
        return f"WeakPreference(tie={self.tie:g})"
