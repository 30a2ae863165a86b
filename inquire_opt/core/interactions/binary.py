"""Binary feedback (Eq. 8/63-65, 72): the teacher says whether the shown trajectory is good."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from inquire_opt.core import response as _response
from inquire_opt.core.interactions.base import FeedbackContext, InteractionType, sigmoid
from inquire_opt.core.types import Feedback, Query, TrajectorySet
from inquire_opt.errors import ConfigurationError, ShapeError
from inquire_opt.paper import PAPER_COSTS

__all__ = ["Binary"]


class Binary(InteractionType):
    """Query q in T; the teacher says good (True) or bad (False).

    With ``p = P_demo(q | w)`` the paper's model (Eq. 8/63-65) is
    ``P(+ | w) = p / ((1 - p)/(N - 1) + p) = e(q) / (e(q) + mean_{j != q} e(j))``:
    q compared with the average trajectory of T; choice 0 is negative, 1 positive.
    The update judges the answer against a contrast set C; ``contrast`` says which:

    - ``"query"`` (the default, the paper's Table 1): C = T \\ q, the rest of the
      sample set the query was chosen from.  That is the set the selection's gain
      (Eq. 8) compares q with, and it costs no new trajectories;
    - ``"fresh"``: C = N trajectories sampled afresh from the query state, as the
      original implementation does (one more sample set per binary answer).

    ``update`` says by which model:

    - ``"mean"`` (the default): the selection's own model, Eq. 8,
      so Eq. 11 maximises the likelihood of the answer that the gain assumed:
      ``P(+ | w) = e(q) / (e(q) + mean_C e(t))``, ``P(- | w) = 1 - P(+ | w)``.
      As sets: c+ = q, c- = C for a positive answer (c+ = C, c- = q for a negative
      one) with every row of C weighted ``1/|C|`` (:meth:`log_weights`);
    - ``"softmax"``: Table 1's sets without weights: a positive answer becomes
      ``e(q) / (e(q) + sum_C e(t))``, the likelihood of a demonstration of q among
      C.  It claims more than the oracle said (Eq. 72: q is in the top quarter of
      T', not the best of C); measured at the paper's scale on the linear system
      (changing state, 10 runs, fresh C) binary-only reaches distance AUC 6.39 with it
      and 4.95 with ``"mean"`` (the paper: 4.91), INQUIRE 3.65 and 3.07.

    The oracle's threshold answer (Eq. 72: good iff q's reward reaches the ``teacher.alpha``
    quantile of the rewards of its own sample set T') is a third model; neither matches it
    exactly.  The noisy teacher's Boltzmann answer is a noisy threshold,
    ``P(good) = sigmoid(beta * (r_q - r_alpha))``; its error model flips the answer.
    """

    UPDATES = ("mean", "softmax")
    CONTRASTS = ("query", "fresh")

    name = "binary"
    agent_name = "binary-only"
    label = "yes-or-no question"
    query_order = "query trajectories q = 0 .. N-1 of T"
    default_cost = PAPER_COSTS["binary"]
    gain_kernel = "inquire_opt.acquisition.information_gain:binary_kernel"
    volume_kernel = "inquire_opt.acquisition.volume_removal:binary_kernel"
    prompt = "Is this a good way to do the task?"
    sample_purposes = {"binary": 1}
    learner_options = {"binary_update": "update", "binary_contrast": "contrast"}

    def __init__(self, update: str = "mean", contrast: str = "query") -> None:
        if update not in self.UPDATES:
            raise ConfigurationError(f"binary update must be one of {', '.join(self.UPDATES)}, got {update!r}")
        if contrast not in self.CONTRASTS:
            raise ConfigurationError(f"binary contrast must be one of {', '.join(self.CONTRASTS)}, got {contrast!r}")
        self.update = update
        self.contrast = contrast

    def with_options(self, **kwargs: Any) -> Binary:
        return Binary(**{"update": self.update, "contrast": self.contrast, **kwargs})

    def num_queries(self, n: int) -> int:
        return n

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _response.binary_log_probabilities(r)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        return Query(self, samples.state, samples.take([int(index)]), samples=samples, index=int(index))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 1:
            raise ShapeError(f"a {self.name} query shows 1 trajectory, got {len(query.trajectories)}")

    def make_feedback(self, query: Query, answer: Any, context: FeedbackContext) -> Feedback:
        if self.contrast == "fresh":
            return Feedback(query=query, answer=answer, contrast=context())
        samples = query.samples
        if samples is None or query.index is None:
            raise ConfigurationError(
                "a binary answer judged against T \\ q needs the query's sample set: build the query with "
                "Binary.make_query(index, samples), or use Binary(contrast='fresh')"
            )
        if len(samples) < 2:
            raise ConfigurationError("a binary answer judged against T \\ q needs at least 2 trajectories in T")
        rest = np.delete(np.arange(len(samples)), int(query.index))
        return Feedback(query=query, answer=answer, contrast=samples.take(rest))

    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        if not isinstance(feedback.answer, (bool, np.bool_)):
            raise ConfigurationError(f"a binary answer is a bool, got {feedback.answer!r}")
        if feedback.contrast is None:
            raise ConfigurationError(
                "binary feedback needs its contrast set (T \\ q, or fresh samples from the query state)"
            )
        q, t = feedback.query.trajectories.phi, feedback.contrast.phi
        return (q, t) if feedback.answer else (t, q)

    def log_weights(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray] | None:
        """``update="mean"``: the rows of T weigh ``-log |T|`` (their mean, Eq. 63), q weighs 0."""
        if self.update == "softmax":
            return None
        if feedback.contrast is None:  # implication() refuses it first
            raise ConfigurationError(
                "binary feedback needs its contrast set (T \\ q, or fresh samples from the query state)"
            )
        n = len(feedback.contrast.phi)
        q, t = np.zeros(1), np.full(n, -math.log(n))
        return (q, t) if feedback.answer else (t, q)

    # ------------------------------------------------------------------ one query's choices
    def n_choices(self, query: Query) -> int:
        return 2

    def answer_of_choice(self, query: Query, choice: int) -> bool:
        return bool(choice)

    def choice_of_answer(self, query: Query, answer: Any) -> int:
        if not isinstance(answer, (bool, np.bool_)):
            raise ConfigurationError(f"a binary answer is a bool, got {answer!r:.60}")
        return int(answer)

    def choice_labels(self, query: Query) -> list[str]:
        return ["Not good", "Good"]

    # ------------------------------------------------------------------ teachers
    def oracle_answer(self, teacher: Any, query: Query, rng: np.random.Generator) -> bool:
        """Eq. 72: positive iff the query's reward reaches the alpha quantile of the rewards
        of the oracle's own sample set T'."""
        return _threshold(teacher, query, rng)[0]

    def noisy_answer(self, teacher: Any, query: Query, rng: np.random.Generator, noise: Any) -> tuple[bool, bool]:
        if noise.model == "boltzmann":
            exact, margin = _threshold(teacher, query, rng)
            good = bool(rng.random() < sigmoid(noise.beta * margin))
            return good == exact, good
        right = self.oracle_answer(teacher, query, rng)
        if rng.random() >= noise.epsilon:
            return True, right
        return False, not right

    # ------------------------------------------------------------------ people
    def parse_answer(self, saved: Mapping[str, Any], query: Query, person: Any) -> bool:
        ((key, value),) = saved.items() if len(saved) == 1 else ((None, None),)
        if key == "good" and isinstance(value, bool):  # the form the study app saved before widgets
            return value
        if key == "choice" and not isinstance(value, bool) and value in (0, 1):
            return bool(value)
        raise ValueError('a yes-or-no answer is {"choice": 1} (good) or {"choice": 0} (not good)')

    def parse_text(self, text: str, query: Query) -> bool:
        word = text.strip().lower()
        if word in ("y", "yes", "g", "good", "2"):  # 2: the number of "Good" in choice_labels
            return True
        if word in ("n", "no", "b", "bad", "1"):
            return False
        raise ValueError("type y (good) or n (not good)")

    def __repr__(self) -> str:
        return f"Binary(update={self.update!r}, contrast={self.contrast!r})"


def _threshold(teacher: Any, query: Query, rng: np.random.Generator) -> tuple[bool, float]:
    """The oracle's binary answer (Eq. 72) and the query's reward margin over the alpha
    quantile (the smallest reward r with ``mean(rewards <= r) >= alpha``)."""
    rewards = teacher.own_samples(query, "binary", rng).phi @ teacher.w_star
    r_q = float(query.trajectories.phi[0] @ teacher.w_star)
    r_alpha = float(np.quantile(rewards, teacher.alpha, method="inverted_cdf"))
    return bool(np.mean(rewards <= r_q) >= teacher.alpha), r_q - r_alpha
