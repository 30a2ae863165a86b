"""Demonstration (Eq. 5/51, 68): the teacher shows the trajectory it would take."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from inquire_opt._validate import finite_number, positive_int
from inquire_opt.core import response as _response
from inquire_opt.core.interactions.base import (
    FeedbackContext,
    InteractionType,
    expect_trajectory,
    parse_trajectory_answer,
    softmax_draw,
)
from inquire_opt.core.types import Feedback, Query, Trajectory, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_COSTS

__all__ = ["Demonstration", "CONTRASTS"]

#: what the learner compares a demonstration with (the c- of its likelihood term): "samples", the
#: query's sample set T (the paper's); "neighbours", perturbations of the demonstration itself
#: (``Domain.neighbours``: alternatives of its own quality, for near-optimal demonstrations);
#: "both", their union
CONTRASTS = ("samples", "neighbours", "both")


class Demonstration(InteractionType):
    """One query, the whole sample set T; the teacher may answer with any trajectory.

    ``log P(c | w) = R[c, w] - logsumexp_t R[t, w]`` (Eq. 5/51).  Implication:
    c+ = the demonstrated trajectory, c- = the query's samples T (``contrast="samples"``,
    the paper's), the demonstration's own neighbourhood (``"neighbours"``: ``n_neighbours``
    perturbations at ``neighbour_scale``, for near-optimal demonstrations) or both.
    ``repeat``: whether a state already demonstrated may be asked again (default: only with
    the paper's contrast, which never asks whether it was answered before; a demonstration
    modelled as an optimum is the same from the same state).

    The oracle (Eq. 68) demonstrates the best under ``w*`` of its own sample set T'
    (``teacher.demonstration="samples"``), of the query's T (``"query"``) or the domain
    optimiser's trajectory (``"optimal"``).
    """

    name = "demonstration"
    agent_name = "demo-only"
    label = "demonstration"
    query_order = "a single query (index 0): the sample set T"
    default_cost = PAPER_COSTS["demonstration"]
    gain_kernel = "inquire_opt.acquisition.information_gain:demonstration_kernel"
    volume_kernel = "inquire_opt.acquisition.volume_removal:demonstration_kernel"
    widget = "inquire_opt.teach.widgets:EDITOR"
    answers_in_terminal = False  # a trajectory is made in the study app's editor
    prompt = "Show the robot how to do the task from this start: set it up, watch how yours turns out, then send it."
    sample_purposes = {"demonstration": 0}
    noise_parameters = {"lower": (0.5, 0.0, 1.0, ("error",))}
    learner_options = {
        "demonstration_contrast": "contrast",
        "repeat_demonstrations": "repeat",
        "n_neighbours": "n_neighbours",
        "neighbour_scale": "neighbour_scale",
    }

    def __init__(
        self,
        contrast: str = "samples",
        repeat: bool | None = None,
        n_neighbours: int = 100,
        neighbour_scale: float = 0.1,
    ) -> None:
        if contrast not in CONTRASTS:
            raise ConfigurationError(f"demonstration_contrast must be one of {', '.join(CONTRASTS)}, got {contrast!r}")
        self.contrast = contrast
        self.repeat = contrast == "samples" if repeat is None else bool(repeat)
        self.n_neighbours = positive_int("n_neighbours", n_neighbours, 1)
        self.neighbour_scale = finite_number("neighbour_scale", neighbour_scale, minimum=0.0, strict=True)

    def with_options(self, **kwargs: Any) -> Demonstration:
        current = {
            "contrast": self.contrast,
            "repeat": self.repeat if "contrast" not in kwargs else None,
            "n_neighbours": self.n_neighbours,
            "neighbour_scale": self.neighbour_scale,
        }
        return Demonstration(**{**current, **kwargs})

    @property
    def asks_once_per_state(self) -> bool:
        return not self.repeat

    def num_queries(self, n: int) -> int:
        return 1

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        return _response.demonstration_log_probabilities(r)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        if index != 0:
            raise ConfigurationError(f"a demonstration has one query (index 0), got index {index}")
        return Query(self, samples.state, samples, samples=samples, index=0)

    def make_feedback(self, query: Query, answer: Any, context: FeedbackContext) -> Feedback:
        if self.contrast == "samples":
            return Feedback(query=query, answer=answer)
        domain = getattr(context, "domain", None)
        if domain is None:
            raise ConfigurationError("a demonstration compared with its neighbourhood needs the learner's domain")
        near = domain.neighbours(
            expect_trajectory(answer, self.name), self.n_neighbours, context.rng, scale=self.neighbour_scale
        )
        if self.contrast == "both":
            near = TrajectorySet(phi=np.vstack([query.trajectories.phi, near.phi]), state=query.state)
        return Feedback(query=query, answer=answer, contrast=near)

    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        demo = expect_trajectory(feedback.answer, self.name)
        contrast = feedback.query.trajectories if feedback.contrast is None else feedback.contrast
        return demo.phi[None, :], contrast.phi

    def choice_of_answer(self, query: Query, answer: Any) -> int:
        demo = expect_trajectory(answer, self.name)
        hits = np.flatnonzero(np.all(query.trajectories.phi == demo.phi, axis=1))
        return int(hits[0]) if hits.size else -1

    def answer_of_choice(self, query: Query, choice: int) -> Any:
        return query.trajectories[int(choice)]

    def parse_answer(self, saved: Mapping[str, Any], query: Query, person: Any) -> Trajectory:
        return parse_trajectory_answer(self.label, saved, person)

    # ------------------------------------------------------------------ teachers
    def oracle_answer(self, teacher: Any, query: Query, rng: np.random.Generator) -> Trajectory:
        """Eq. 68: the best under ``w*`` of the oracle's T' (or T, or the domain's optimum)."""
        if teacher.demonstration == "optimal":
            best: Trajectory = teacher.domain.optimal_trajectory(query.state, teacher.w_star, rng)
            return best
        own = _demonstration_set(teacher, query, rng)
        return own[int(np.argmax(own.phi @ teacher.w_star))]

    def noisy_answer(self, teacher: Any, query: Query, rng: np.random.Generator, noise: Any) -> tuple[bool, Trajectory]:
        """Boltzmann: a draw from ``softmax(beta * phi . w*)`` over the oracle's set; error: with
        probability epsilon a uniform draw from the lower ``lower`` fraction of that set."""
        if noise.model == "boltzmann":
            own = _demonstration_set(teacher, query, rng)
            rewards = own.phi @ teacher.w_star
            k = softmax_draw(rewards, noise.beta, rng)
            return k == int(np.argmax(rewards)), own[k]
        right = self.oracle_answer(teacher, query, rng)
        if rng.random() >= noise.epsilon:
            return True, right
        own = _demonstration_set(teacher, query, rng)  # T' (also for demonstration="optimal"), or T
        order = np.argsort(own.phi @ teacher.w_star, kind="stable")
        low = order[: max(1, int(math.ceil(noise.lower * len(order))))]
        other = own[int(low[rng.integers(len(low))])]
        return bool(np.array_equal(other.phi, right.phi)), other

    def check_noise(self, noise: Any, teacher: Any) -> None:
        if noise.model == "error" and noise.lower == 0.0 and noise.epsilon > 0:
            raise ConfigurationError("noisy teacher: demonstration.lower must be > 0 (the fraction to draw from)")
        if teacher.demonstration == "optimal" and noise.model == "boltzmann" and not noise.perfect:
            raise ConfigurationError(
                "noisy teacher: a Boltzmann demonstration draws from a sample set; with "
                "demonstration=optimal use the error model (demonstration.model=error)"
            )

    def __repr__(self) -> str:
        if self.contrast == "samples" and self.repeat:
            return "Demonstration()"
        return f"Demonstration(contrast={self.contrast!r}, repeat={self.repeat!r})"


def _demonstration_set(teacher: Any, query: Query, rng: np.random.Generator) -> TrajectorySet:
    if teacher.demonstration == "query":
        return query.trajectories
    own: TrajectorySet = teacher.own_samples(query, "demonstration", rng)
    return own
