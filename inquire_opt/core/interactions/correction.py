"""Correction (Eq. 7/62, 69-71): the teacher improves the shown trajectory."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from inquire_opt.core import response as _response
from inquire_opt.core.interactions.base import InteractionType, expect_trajectory, parse_trajectory_answer, softmax_draw
from inquire_opt.core.types import Feedback, Query, Trajectory, TrajectorySet
from inquire_opt.errors import ShapeError
from inquire_opt.paper import PAPER_COSTS

__all__ = ["Correction", "correction_candidates"]


class Correction(InteractionType):
    """Query q in T; the teacher answers with an improved trajectory (choice c in T).

    The paper's ratio ``e(c) / (e(c) + e(q))`` (Eq. 7/62) does not sum to one
    over c; as in the reference implementation it is normalised over the
    choice set T (c = q included), which makes it a distribution:
    ``log P(c | q, w) = S[q,c,w] - logsumexp_c' S[q,c',w]`` with
    ``S = R[c] - logaddexp(R[c], R[q])``.  Implication: c+ = the teacher's
    trajectory, c- = the query trajectory.

    The oracle (Eq. 69-71) rejection-samples trajectories at least as good as q and takes
    the best ratio of reward gain to ``exp(distance)`` (``correction_candidates``);
    the noisy teacher draws from ``softmax(beta * score)`` over those candidates, or with an
    error rate returns a uniformly random trajectory of the oracle's first batch.
    """

    name = "correction"
    agent_name = "corrections-only"
    label = "correction"
    query_order = "query trajectories q = 0 .. N-1 of T"
    default_cost = PAPER_COSTS["correction"]
    gain_kernel = "inquire_opt.acquisition.information_gain:correction_kernel"
    volume_kernel = "inquire_opt.acquisition.volume_removal:correction_kernel"
    widget = "inquire_opt.teach.widgets:EDITOR"
    answers_in_terminal = False  # a trajectory is made in the study app's editor
    prompt = "Improve the robot's try: change it until it does the task better, then send your correction."
    sample_purposes = {"correction": 2}
    #: the study app's editor starts from the shown trajectory
    edits_shown = True

    def num_queries(self, n: int) -> int:
        return n

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _response.correction_log_probabilities(r)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        return Query(self, samples.state, samples.take([int(index)]), samples=samples, index=int(index))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 1:
            raise ShapeError(f"a {self.name} query shows 1 trajectory, got {len(query.trajectories)}")

    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        corrected = expect_trajectory(feedback.answer, self.name)
        return corrected.phi[None, :], feedback.query.trajectories.phi

    def answer_of_choice(self, query: Query, choice: int) -> Any:
        pool = query.samples if query.samples is not None else query.trajectories  # as choice_of_answer
        return pool[int(choice)]

    def choice_of_answer(self, query: Query, answer: Any) -> int:
        corrected = expect_trajectory(answer, self.name)
        pool = query.samples if query.samples is not None else query.trajectories
        hits = np.flatnonzero(np.all(pool.phi == corrected.phi, axis=1))
        return int(hits[0]) if hits.size else -1

    def parse_answer(self, saved: Mapping[str, Any], query: Query, person: Any) -> Trajectory:
        return parse_trajectory_answer(self.label, saved, person)

    # ------------------------------------------------------------------ teachers
    def oracle_answer(self, teacher: Any, query: Query, rng: np.random.Generator) -> Trajectory:
        """Eq. 69-71; if the sampling budget finds nothing better than q, q itself (a
        correction that changes nothing, counted in ``stats["correction_fallbacks"]``): never
        the domain's optimum, which on parameter estimation is ``w*`` itself."""
        found = correction_candidates(teacher, query, rng)
        if found is None:
            return query.trajectories[0]
        candidates, score = found
        return candidates[int(np.argmax(score))]

    def noisy_answer(self, teacher: Any, query: Query, rng: np.random.Generator, noise: Any) -> tuple[bool, Trajectory]:
        if noise.model == "boltzmann":
            found = correction_candidates(teacher, query, rng)
            if found is None:
                return True, query.trajectories[0]
            candidates, score = found
            k = softmax_draw(score, noise.beta, rng)
            return k == int(np.argmax(score)), candidates[k]
        right = self.oracle_answer(teacher, query, rng)
        if rng.random() >= noise.epsilon:
            return True, right
        batch = teacher.own_samples(query, "correction", rng, 0)
        other = batch[int(rng.integers(len(batch)))]
        return bool(np.array_equal(other.phi, right.phi)), other


def correction_candidates(
    teacher: Any, query: Query, rng: np.random.Generator
) -> tuple[TrajectorySet, np.ndarray] | None:
    """The rejection-sampled trajectories better than q under ``w*`` (Eq. 69) and their
    log-ratio scores ``log(r(c) - r(q)) - distance(c, q)`` (Eq. 71; the normalisers of Eq. 71
    are constants and do not change the argmax), or None when the budget
    (``teacher.max_rejection_rounds`` batches of ``teacher.n_trajectories``) finds none
    (counted in ``stats["correction_fallbacks"]``; fewer than N found:
    ``stats["correction_short_samples"]``)."""
    q = query.trajectories[0]
    w = teacher.w_star
    r_q = float(q.phi @ w)
    domain, n = teacher.domain, teacher.n_trajectories
    kept: list[TrajectorySet] = []
    count = 0
    for attempt in range(teacher.max_rejection_rounds):
        batch = teacher.own_samples(query, "correction", rng, attempt)
        good = np.flatnonzero(batch.phi @ w > r_q)
        if good.size:
            kept.append(batch.take(good[: n - count]))
            count += min(good.size, n - count)
        if count >= n:
            break
    if count == 0:
        teacher.stats["correction_fallbacks"] += 1
        return None
    if count < n:
        teacher.stats["correction_short_samples"] += 1
    phi = np.concatenate([k.phi for k in kept])  # as one matrix: the scores of every earlier version
    score = np.log(phi @ w - r_q) - np.concatenate([domain.distance(k, q) for k in kept])
    return _joined(kept), score


def _joined(parts: list[TrajectorySet]) -> TrajectorySet:
    """One set of the trajectories of ``parts`` (all from the same state), in order."""
    if len(parts) == 1:
        return parts[0]

    def cat(name: str) -> np.ndarray | None:
        arrays = [getattr(p, name) for p in parts]
        return None if any(a is None for a in arrays) else np.concatenate(arrays)

    return TrajectorySet(
        phi=np.concatenate([p.phi for p in parts]), state=parts[0].state, controls=cat("controls"), states=cat("states")
    )
