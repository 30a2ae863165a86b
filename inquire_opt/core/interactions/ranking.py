"""Ranking of k (Plackett-Luce): the teacher orders k shown trajectories, best first.

Written through the public hooks of :class:`InteractionType`: its oracle and noise models
are the generic defaults (the most likely order under ``w*``, which is the order by
reward; Boltzmann draws from its own Plackett-Luce probabilities), its widget the study
app's ordering widget.  The query space cannot be every k-subset of T (C(1000, 3) is
1.7e8), so it is a short list of candidates built greedily from the best pairs.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import threading
from collections.abc import Mapping
from typing import Any

import numpy as np

from inquire_opt.core.interactions.base import FeedbackContext, InteractionType
from inquire_opt.core.types import Feedback, Query, TrajectorySet
from inquire_opt.errors import ConfigurationError, ShapeError

__all__ = ["Ranking", "plackett_luce_log_probabilities", "pair_gains", "greedy_candidates"]


def plackett_luce_log_probabilities(x: np.ndarray, orders: np.ndarray) -> np.ndarray:
    """log P(order | w) of every order, ``sum_j [R_{o_j} - logsumexp_{l >= j} R_{o_l}]``,
    as (..., O, M) from the rewards ``x`` (..., k, M) of k trajectories; ``orders`` (O, k)."""
    ranked = x[..., orders, :]  # (..., O, k, M)
    tail = np.logaddexp.accumulate(ranked[..., ::-1, :], axis=-2)[..., ::-1, :]
    log_p: np.ndarray = (ranked - tail)[..., :-1, :].sum(axis=-2)
    return log_p


def _mutual_information(log_p: np.ndarray) -> np.ndarray:
    """Eq. 9 divided by M of (..., C, M) log probabilities."""
    m = log_p.shape[-1]
    p = np.exp(log_p)
    s = p.sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_log_s = np.where(s > 0, s * np.log(s), 0.0).sum(axis=-1)
    gain: np.ndarray = math.log(m) + ((p * log_p).sum(axis=(-2, -1)) - s_log_s) / m
    return gain


def pair_gains(r: np.ndarray) -> np.ndarray:
    """The information gain of every pair i < j as a comparison (Eq. 6/9), in
    ``numpy.triu_indices`` order, row by row (memory N M)."""
    n, m = r.shape
    out = np.empty(n * (n - 1) // 2)
    start = 0
    for i in range(n - 1):
        d = r[i] - r[i + 1 :]
        log_p = np.stack([-np.logaddexp(0.0, -d), -np.logaddexp(0.0, d)], axis=1)  # (rows, 2, M)
        out[start : start + n - i - 1] = _mutual_information(log_p)
        start += n - i - 1
    return out


def greedy_candidates(
    r: np.ndarray, k: int, count: int, orders: np.ndarray, gains: np.ndarray | None = None
) -> list[tuple[int, ...]]:
    """``count`` k-subsets of T: each of the ``count`` best pairs by comparison gain (``gains``,
    in triu order; default :func:`pair_gains`), completed one trajectory at a time by the one
    that maximises the ranking's gain (ties: the lowest index), as sorted index tuples in the
    order of their pairs."""
    n = r.shape[0]
    gains = pair_gains(r) if gains is None else gains
    best = np.argsort(-gains, kind="stable")[:count]
    rows, cols = np.triu_indices(n, 1)
    out = []
    for p in best:
        chosen = [int(rows[p]), int(cols[p])]
        while len(chosen) < k:
            rest = np.setdiff1d(np.arange(n), chosen)
            sets = np.concatenate([np.broadcast_to(chosen, (len(rest), len(chosen))), rest[:, None]], axis=1)
            size = len(chosen) + 1
            if size == 3:  # the common case, without the general accumulation
                g = _mutual_information(_triple_log_probabilities(r[sets[0, 0]], r[sets[0, 1]], r[rest]))
            else:
                g = _mutual_information(plackett_luce_log_probabilities(r[sets], orders_of(size)))
            chosen.append(int(rest[int(np.argmax(g))]))
        out.append(tuple(sorted(chosen)))
    return out


def _triple_log_probabilities(ra: np.ndarray, rb: np.ndarray, rc: np.ndarray) -> np.ndarray:
    """:func:`plackett_luce_log_probabilities` of the triples (a, b, c_l), (L, 6, M), with
    ``ra``, ``rb`` (M,) and ``rc`` (L, M): ``log P(x, y, z) = R_x + R_y - L3 - logaddexp(R_y, R_z)``
    in the order of :func:`orders_of` (3)."""
    ra, rb = np.broadcast_to(ra, rc.shape), np.broadcast_to(rb, rc.shape)
    l3 = np.logaddexp(np.logaddexp(ra, rb), rc)
    l_bc, l_ac, l_ab = np.logaddexp(rb, rc), np.logaddexp(ra, rc), np.logaddexp(ra, rb)
    log_p: np.ndarray = (
        np.stack(
            [ra + rb - l_bc, ra + rc - l_bc, rb + ra - l_ac, rb + rc - l_ac, rc + ra - l_ab, rc + rb - l_ab], axis=1
        )
        - l3[:, None, :]
    )
    return log_p


def orders_of(k: int) -> np.ndarray:
    """Every order of k items (k! rows), in :func:`itertools.permutations` order."""
    return np.array(list(itertools.permutations(range(k))), dtype=np.intp)


class Ranking(InteractionType):
    """k trajectories of T; the teacher orders them, best first (the answer: a tuple of the
    shown positions, best first).

    Plackett-Luce: ``P(o | w) = prod_j e(o_j) / sum_{l >= j} e(o_l)`` with ``e = exp(R)``, so
    a ranking is ``k - 1`` likelihood terms of Eq. 11: c+ = the j-th, c- = those ranked below
    it (:meth:`make_feedback` returns them as ``k - 1`` feedback items).

    The query space is ``candidates`` k-subsets (default 20), rebuilt from the reward matrix
    whenever the gains or probabilities are computed (``greedy_candidates``: the best
    pairs by comparison gain, each completed greedily by the ranking's gain; the same R, by
    content, gives the same list however it is scored); ``make_query`` takes its index into the
    latest list of this thread.  Before any reward matrix (a random
    acquisition), the candidates are the windows (q, q+1, ..., q+k-1).
    """

    name = "ranking"
    agent_name = "rankings-only"
    label = "ranking"
    query_order = "the candidate k-subsets of the latest reward matrix (greedy from the best pairs)"
    widget = "inquire_opt.teach.widgets:ORDER"
    gain_kernel = "inquire_opt.acquisition.ranking:ranking_kernel"
    prompt = "Put these in order, from the one that does the task best to the one that does it worst."
    #: beyond the paper: INQUIRE asks it when it is named (``--interactions``), not by default
    offered_by_default = False
    learner_options = {"ranking_k": "k", "ranking_candidates": "candidates"}

    def __init__(self, k: int = 3, candidates: int = 20) -> None:
        for key, value, low in (("k", k, 2), ("candidates", candidates, 1)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ConfigurationError(f"ranking {key} must be an integer >= {low}, got {value!r}")
        if k > 5:
            raise ConfigurationError(f"ranking k must be at most 5 (k! orders per query), got {k}")
        self.k, self.candidates = int(k), int(candidates)
        self.orders = orders_of(self.k)
        self._latest = threading.local()

    def with_options(self, **kwargs: Any) -> Ranking:
        return Ranking(**{"k": self.k, "candidates": self.candidates, **kwargs})

    def check_samples(self, n: int) -> None:
        if n < self.k:
            raise ConfigurationError(f"ranking queries of {self.k} need N >= {self.k} trajectories, got N={n}")

    def num_queries(self, n: int) -> int:
        return min(self.candidates, n * (n - 1) // 2)

    def _sets(self, n: int) -> list[tuple[int, ...]]:
        latest = getattr(self._latest, "sets", None)
        if latest is not None and latest[0] == n:
            sets: list[tuple[int, ...]] = latest[1]
            return sets
        return [tuple((q + j) % n for j in range(self.k)) for q in range(self.num_queries(n))]

    def log_probabilities(self, r: np.ndarray, pair_gains: np.ndarray | None = None) -> np.ndarray:
        """Dense (Q, k!, M) over the candidates built from ``r`` (``pair_gains``: the pairs'
        comparison gains when the caller has them, e.g. from the fast preference kernel)."""
        n = r.shape[0]
        self.check_samples(n)
        key = (r.shape, hashlib.blake2b(np.ascontiguousarray(r).tobytes(), digest_size=16).digest())
        latest = getattr(self._latest, "built", None)
        if latest is not None and latest[0] == key:  # the same R again: the same candidates, however built
            sets = latest[1]
        else:
            sets = greedy_candidates(r, self.k, self.num_queries(n), self.orders, pair_gains)
            self._latest.built = (key, sets)
        self._latest.sets = (n, sets)
        return plackett_luce_log_probabilities(r[np.array(sets)], self.orders)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        sets = self._sets(len(samples))
        if not 0 <= int(index) < len(sets):
            raise ConfigurationError(f"ranking index {index} out of range ({len(sets)} candidates)")
        shown = list(sets[int(index)])
        return Query(self, samples.state, samples.take(shown), samples=samples, index=tuple(shown))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != self.k:
            raise ShapeError(f"a ranking query shows {self.k} trajectories, got {len(query.trajectories)}")

    # ------------------------------------------------------------------ one query's choices: the k! orders
    def query_log_probabilities(self, query: Query, r: np.ndarray) -> np.ndarray:
        return plackett_luce_log_probabilities(r[list(query.index)], self.orders)

    def n_choices(self, query: Query) -> int:
        return len(self.orders)

    def answer_of_choice(self, query: Query, choice: int) -> tuple[int, ...]:
        return tuple(int(i) for i in self.orders[int(choice)])

    def choice_of_answer(self, query: Query, answer: Any) -> int:
        try:
            order = tuple(int(i) for i in answer)
        except (TypeError, ValueError):
            raise ConfigurationError(f"a ranking answer is an order of 0 .. {self.k - 1}, got {answer!r:.60}") from None
        if sorted(order) != list(range(self.k)) or any(isinstance(i, bool) for i in answer):
            raise ConfigurationError(f"a ranking answer is an order of 0 .. {self.k - 1}, got {answer!r:.60}")
        return int(np.flatnonzero((self.orders == order).all(axis=1))[0])

    def choice_labels(self, query: Query) -> list[str]:
        return [" > ".join(chr(65 + int(i)) for i in order) for order in self.orders]

    # ------------------------------------------------------------------ learning
    def make_feedback(self, query: Query, answer: Any, context: FeedbackContext) -> list[Feedback]:
        order = self.answer_of_choice(query, self.choice_of_answer(query, answer))
        shown = query.trajectories
        return [
            Feedback(query=query, answer=order, contrast=shown.take(list(order[j + 1 :]))) for j in range(self.k - 1)
        ]

    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        order = self.answer_of_choice(feedback.query, self.choice_of_answer(feedback.query, feedback.answer))
        if feedback.contrast is None:  # the whole ranking's first term
            return feedback.query.trajectories.phi[[order[0]]], feedback.query.trajectories.phi[list(order[1:])]
        stage = self.k - 1 - len(feedback.contrast)
        return feedback.query.trajectories.phi[[order[stage]]], feedback.contrast.phi

    # ------------------------------------------------------------------ people
    def parse_answer(self, saved: Mapping[str, Any], query: Query, person: Any) -> tuple[int, ...]:
        order = saved.get("order") if set(saved) == {"order"} else None
        if not isinstance(order, list) or any(isinstance(i, bool) or not isinstance(i, int) for i in order):
            raise ValueError(f'a ranking answer is {{"order": [...]}}, the {self.k} shown ones best first')
        try:
            return self.answer_of_choice(query, self.choice_of_answer(query, order))
        except ConfigurationError as exc:
            raise ValueError(str(exc)) from None

    def parse_text(self, text: str, query: Query) -> tuple[int, ...]:
        words = text.replace(">", " ").replace(",", " ").split()
        if len(words) == 1 and words[0].isdigit() and 1 <= int(words[0]) <= len(self.orders):
            return self.answer_of_choice(query, int(words[0]) - 1)
        try:
            order = [ord(w.upper()) - 65 if w.isalpha() else int(w) - 1 for w in words]
            return self.answer_of_choice(query, self.choice_of_answer(query, order))
        except (ValueError, ConfigurationError):
            raise ValueError("type the letters best first (e.g. B A C), or an answer's number") from None

    def answer_columns(self, query: Query, answer: Any) -> dict[str, Any]:
        return {
            "answer": self.choice_of_answer(query, answer),
            "answer_phi": None,
            "answer_order": [int(i) for i in answer],
        }

    def __repr__(self) -> str:
        return f"Ranking(k={self.k}, candidates={self.candidates})"
