"""Preference (Eq. 6/59): the teacher picks the better of two shown trajectories."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from inquire_opt.core import response as _response
from inquire_opt.core.interactions.base import InteractionType, shown_rewards, sigmoid
from inquire_opt.core.types import Feedback, Query, TrajectorySet
from inquire_opt.errors import ConfigurationError, ShapeError
from inquire_opt.paper import PAPER_COSTS

__all__ = ["Preference", "PairQueries", "pair_of_index"]


def pair_of_index(index: int, n: int) -> tuple[int, int]:
    """The pair (i, j) at position ``index`` of ``numpy.triu_indices(n, 1)``."""
    total = n * (n - 1) // 2
    if not 0 <= index < total:
        raise ConfigurationError(f"pair index {index} out of range for N={n} ({total} pairs)")
    # rows i hold n-1-i pairs; the first pair of row i is at i*(2n-i-1)/2
    i = int((2 * n - 1 - math.sqrt((2 * n - 1) ** 2 - 8 * index)) // 2)
    while i > 0 and i * (2 * n - i - 1) // 2 > index:
        i -= 1
    while (i + 1) * (2 * n - i - 2) // 2 <= index:
        i += 1
    j = index - i * (2 * n - i - 1) // 2 + i + 1
    return i, int(j)


class PairQueries:
    """The query space of a question about two trajectories of T: the pairs i < j in
    ``numpy.triu_indices(N, 1)`` order (a mixin for :class:`InteractionType` subclasses)."""

    name: ClassVar[str]  # the interaction type's

    def num_queries(self, n: int) -> int:
        return n * (n - 1) // 2

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        i, j = pair_of_index(int(index), len(samples))
        return Query(self, samples.state, samples.take([i, j]), samples=samples, index=(i, j))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 2:
            raise ShapeError(f"a {self.name} query shows 2 trajectories, got {len(query.trajectories)}")


class Preference(PairQueries, InteractionType):
    """Unordered pairs i < j of T; the teacher picks one (answer 0 = i, 1 = j).

    ``log P(i | w) = R[i, w] - logaddexp(R[i, w], R[j, w])`` (Eq. 6/59).
    Implication: c+ = the chosen trajectory, c- = the other.  The oracle picks the one of
    higher reward under ``w*`` (ties: the first shown); the noisy teacher answers by
    Bradley-Terry, ``P(choose j) = sigmoid(beta * (r_j - r_i))``, or with an error rate by a
    uniformly random one of the two.
    """

    name = "preference"
    agent_name = "preferences-only"
    label = "comparison"
    query_order = "pairs (i, j), i < j, in numpy.triu_indices(N, 1) order"
    default_cost = PAPER_COSTS["preference"]
    gain_kernel = "inquire_opt.acquisition.information_gain:preference_kernel"
    volume_kernel = "inquire_opt.acquisition.volume_removal:preference_kernel"
    prompt = "Which of these two does the task better? Pick one."

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _response.preference_log_probabilities(r)

    @staticmethod
    def pair(index: int, n: int) -> tuple[int, int]:
        """The pair (i, j) at position ``index`` of ``numpy.triu_indices(n, 1)``."""
        return pair_of_index(index, n)

    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        choice: Any = feedback.answer
        if isinstance(choice, (bool, np.bool_)) or choice not in (0, 1):
            raise ConfigurationError(f"a {self.name} answer is 0 or 1 (the chosen trajectory), got {choice!r}")
        phi = feedback.query.trajectories.phi
        return phi[[choice]], phi[[1 - choice]]

    # ------------------------------------------------------------------ one query's choices
    def query_log_probabilities(self, query: Query, r: np.ndarray) -> np.ndarray:
        i, j = query.index
        denom = np.logaddexp(r[i], r[j])
        log_p: np.ndarray = np.stack([r[i] - denom, r[j] - denom])
        return log_p

    def n_choices(self, query: Query) -> int:
        return 2

    def choice_labels(self, query: Query) -> list[str]:
        return ["A does it better", "B does it better"]

    # ------------------------------------------------------------------ teachers
    def oracle_answer(self, teacher: Any, query: Query, rng: np.random.Generator) -> int:
        """The shown trajectory of higher reward (ties go to the first shown)."""
        return int(np.argmax(shown_rewards(query, teacher.w_star)))

    def noisy_answer(self, teacher: Any, query: Query, rng: np.random.Generator, noise: Any) -> tuple[bool, int]:
        r = shown_rewards(query, teacher.w_star)
        right = int(np.argmax(r))
        if noise.model == "boltzmann":
            choice = int(rng.random() < sigmoid(noise.beta * float(r[1] - r[0])))
            return choice == right, choice
        if rng.random() >= noise.epsilon:
            return True, right
        choice = int(rng.integers(2))
        return choice == right, choice

    # ------------------------------------------------------------------ people
    def parse_answer(self, saved: Mapping[str, Any], query: Query, person: Any) -> int:
        choice = saved.get("choice") if set(saved) == {"choice"} else None
        if isinstance(choice, bool) or choice not in (0, 1):
            raise ValueError('a comparison answer is {"choice": 0} (A) or {"choice": 1} (B)')
        return int(choice)

    def parse_text(self, text: str, query: Query) -> int:
        word = text.strip().lower()
        if word in ("a", "1"):
            return 0
        if word in ("b", "2"):
            return 1
        raise ValueError("type a or b")
