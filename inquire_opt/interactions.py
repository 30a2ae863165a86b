"""The interaction types of Table 1: demonstration, preference, correction, binary.

Each type is a small class with one job: it defines its query space over the
N sampled trajectories T (and the order of its queries), its choice space, the
response log probabilities from the shared reward matrix
``R = beta * Phi @ Omega.T`` (N, M), the expected gain of each query (Eq. 9),
the implication ``(c+, c-)`` of an answer (Table 1), and how the oracle teacher
of Appendix B.2 answers it.  Types are found by name through
:data:`INTERACTIONS`; registering a fifth type needs no edit anywhere else.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, Callable, ClassVar

import numpy as np

from . import gain as _gain
from .errors import ConfigurationError, ShapeError
from .registry import Registry
from .types import Feedback, Query, Trajectory, TrajectorySet

if TYPE_CHECKING:  # pragma: no cover
    from .teachers import OracleTeacher

__all__ = [
    "InteractionType",
    "Demonstration",
    "Preference",
    "Correction",
    "Binary",
    "INTERACTIONS",
    "get_interaction",
    "register_interaction",
]


class InteractionType(ABC):
    """One kind of question.  Subclasses set ``name`` and ``agent_name`` and
    implement the abstract methods; gains default to the dense formula."""

    name: ClassVar[str]
    #: name of the single-type baseline agent built from this type
    agent_name: ClassVar[str]
    #: the query order that ``gains`` and ``make_query`` share
    query_order: ClassVar[str]

    @abstractmethod
    def num_queries(self, n: int) -> int:
        """Number of queries over N sampled trajectories."""

    @abstractmethod
    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        """Dense log P(c | q, w) as (Q, C, M) from R (N, M); for small N and tests."""

    def gains(self, r: np.ndarray, workspace: _gain.GainWorkspace | None = None) -> np.ndarray:
        """Expected information gain of every query, shape (Q,), in ``query_order``."""
        return _gain.gain_from_log_probabilities(self.log_probabilities(r))

    @abstractmethod
    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        """The query with position ``index`` in ``query_order``."""

    @abstractmethod
    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        """Feature sets ``(c+, c-)`` of an answer (Table 1)."""

    @abstractmethod
    def oracle_answer(self, query: Query, teacher: "OracleTeacher", rng: np.random.Generator) -> Any:
        """The oracle teacher's answer (Appendix B.2)."""

    def validate_query(self, query: Query) -> None:
        """Raise if ``query`` does not have the shape this type expects."""

    def make_feedback(self, query: Query, answer: Any, resample: Callable[[], TrajectorySet]) -> Feedback:
        """Feedback from the learner's side; ``resample()`` draws fresh samples T
        from the query state (used by binary feedback)."""
        return Feedback(query=query, answer=answer)

    def check_samples(self, n: int) -> None:
        if n < 2:
            raise ConfigurationError(f"{self.name} queries need N >= 2 sampled trajectories, got N={n}")

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _expect_trajectory(answer: Any, kind: str) -> Trajectory:
    if not isinstance(answer, Trajectory):
        raise ConfigurationError(f"a {kind} answer must be a Trajectory, got {type(answer).__name__}")
    return answer


class Demonstration(InteractionType):
    """One query, the whole sample set T; the teacher may answer with any trajectory.

    ``log P(c | w) = R[c, w] - logsumexp_t R[t, w]`` (Eq. 5/51).  Implication:
    c+ = the demonstrated trajectory, c- = the query's samples T.
    """

    name = "demonstration"
    agent_name = "demo-only"
    query_order = "a single query (index 0): the sample set T"

    def num_queries(self, n: int) -> int:
        return 1

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        return _gain.demonstration_log_probabilities(r)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        if index != 0:
            raise ConfigurationError(f"a demonstration has one query (index 0), got index {index}")
        return Query(self.name, samples.state, samples, samples=samples, index=0)

    def implication(self, feedback: Feedback):
        demo = _expect_trajectory(feedback.answer, self.name)
        return demo.phi[None, :], feedback.query.trajectories.phi

    def oracle_answer(self, query: Query, teacher: "OracleTeacher", rng: np.random.Generator) -> Trajectory:
        return teacher.domain.optimal_trajectory(query.state, teacher.w_star, rng)


class Preference(InteractionType):
    """Unordered pairs i < j of T; the teacher picks one (answer 0 = i, 1 = j).

    ``log P(i | w) = R[i, w] - logaddexp(R[i, w], R[j, w])`` (Eq. 6/59).
    Implication: c+ = the chosen trajectory, c- = the other.
    """

    name = "preference"
    agent_name = "preferences-only"
    query_order = "pairs (i, j), i < j, in numpy.triu_indices(N, 1) order"

    def num_queries(self, n: int) -> int:
        return n * (n - 1) // 2

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _gain.preference_log_probabilities(r)

    def gains(self, r: np.ndarray, workspace: _gain.GainWorkspace | None = None) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _gain.preference_gains(r, workspace)

    @staticmethod
    def pair(index: int, n: int) -> tuple[int, int]:
        """The pair (i, j) at position ``index`` of ``numpy.triu_indices(n, 1)``."""
        total = n * (n - 1) // 2
        if not 0 <= index < total:
            raise ConfigurationError(f"preference index {index} out of range for N={n} ({total} pairs)")
        # rows i hold n-1-i pairs; the first pair of row i is at i*(2n-i-1)/2
        i = int((2 * n - 1 - math.sqrt((2 * n - 1) ** 2 - 8 * index)) // 2)
        while i > 0 and i * (2 * n - i - 1) // 2 > index:
            i -= 1
        while (i + 1) * (2 * n - i - 2) // 2 <= index:
            i += 1
        j = index - i * (2 * n - i - 1) // 2 + i + 1
        return i, int(j)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        i, j = self.pair(int(index), len(samples))
        return Query(self.name, samples.state, samples.take([i, j]), samples=samples, index=(i, j))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 2:
            raise ShapeError(f"a preference query shows 2 trajectories, got {len(query.trajectories)}")

    def implication(self, feedback: Feedback):
        choice = feedback.answer
        if isinstance(choice, (bool, np.bool_)) or choice not in (0, 1):
            raise ConfigurationError(f"a preference answer is 0 or 1 (the chosen trajectory), got {choice!r}")
        phi = feedback.query.trajectories.phi
        return phi[[choice]], phi[[1 - choice]]

    def oracle_answer(self, query: Query, teacher: "OracleTeacher", rng: np.random.Generator) -> int:
        rewards = query.trajectories.phi @ teacher.w_star
        return int(np.argmax(rewards))  # ties go to the first shown


class Correction(InteractionType):
    """Query q in T; the teacher answers with an improved trajectory (choice c in T).

    The paper's ratio ``e(c) / (e(c) + e(q))`` (Eq. 7/62) does not sum to one
    over c; as in the reference implementation it is normalised over the
    choice set T (c = q included), which makes it a distribution:
    ``log P(c | q, w) = S[q,c,w] - logsumexp_c' S[q,c',w]`` with
    ``S = R[c] - logaddexp(R[c], R[q])``.  Implication: c+ = the teacher's
    trajectory, c- = the query trajectory.
    """

    name = "correction"
    agent_name = "corrections-only"
    query_order = "query trajectories q = 0 .. N-1 of T"

    def num_queries(self, n: int) -> int:
        return n

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _gain.correction_log_probabilities(r)

    def gains(self, r: np.ndarray, workspace: _gain.GainWorkspace | None = None) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _gain.correction_gains(r, workspace)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        return Query(self.name, samples.state, samples.take([int(index)]), samples=samples, index=int(index))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 1:
            raise ShapeError(f"a correction query shows 1 trajectory, got {len(query.trajectories)}")

    def implication(self, feedback: Feedback):
        corrected = _expect_trajectory(feedback.answer, self.name)
        return corrected.phi[None, :], feedback.query.trajectories.phi

    def oracle_answer(self, query: Query, teacher: "OracleTeacher", rng: np.random.Generator) -> Trajectory:
        """Eq. 69-71: rejection-sample trajectories at least as good as q, then take
        the best ratio of reward gain to ``exp(distance)``.  The normalisers of
        Eq. 71 are constants and do not change the argmax; the ratio is
        compared in log space.  If the sampling budget finds nothing better
        than q, the domain's optimal trajectory is used when it improves on q,
        otherwise q itself is returned (a correction that changes nothing);
        ``teacher.stats`` counts both cases."""
        q = query.trajectories[0]
        w = teacher.w_star
        r_q = float(q.phi @ w)
        domain, n = teacher.domain, teacher.n_samples
        kept: list[TrajectorySet] = []
        count = 0
        for _ in range(teacher.max_rejection_rounds):
            batch = domain.sample_trajectories(query.state, n, rng)
            good = np.flatnonzero(batch.phi @ w > r_q)
            if good.size:
                kept.append(batch.take(good[: n - count]))
                count += min(good.size, n - count)
            if count >= n:
                break
        if count == 0:
            teacher.stats["correction_fallbacks"] += 1
            best = domain.optimal_trajectory(query.state, w, rng)
            return best if float(best.phi @ w) > r_q else q
        if count < n:
            teacher.stats["correction_short_samples"] += 1
        phi = np.concatenate([k.phi for k in kept])
        score = np.log(phi @ w - r_q) - np.concatenate([domain.distance(k, q) for k in kept])
        best = int(np.argmax(score))
        for k in kept:
            if best < len(k):
                return k[best]
            best -= len(k)
        raise AssertionError("unreachable")  # pragma: no cover


class Binary(InteractionType):
    """Query q in T; the teacher says good (True) or bad (False).

    With ``p = P_demo(q | w)`` the paper's model (Eq. 8/63-65) is
    ``P(+ | w) = p / ((1 - p)/(N - 1) + p) = e(q) / (e(q) + mean_{j != q} e(j))``;
    choice 0 is negative, 1 positive.  Implication with T sampled afresh from
    the query state: + gives c+ = q, c- = T; - gives c+ = T, c- = q.

    Known mismatch, kept on purpose to follow the paper: the oracle answers by
    a 75th-percentile threshold (Eq. 72) and the update uses a softmax against
    fresh samples, while selection uses the formula above; the three models of
    a binary answer are not the same model.
    """

    name = "binary"
    agent_name = "binary-only"
    query_order = "query trajectories q = 0 .. N-1 of T"

    def num_queries(self, n: int) -> int:
        return n

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _gain.binary_log_probabilities(r)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        return Query(self.name, samples.state, samples.take([int(index)]), samples=samples, index=int(index))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 1:
            raise ShapeError(f"a binary query shows 1 trajectory, got {len(query.trajectories)}")

    def make_feedback(self, query: Query, answer: Any, resample: Callable[[], TrajectorySet]) -> Feedback:
        return Feedback(query=query, answer=answer, contrast=resample())

    def implication(self, feedback: Feedback):
        if not isinstance(feedback.answer, (bool, np.bool_)):
            raise ConfigurationError(f"a binary answer is a bool, got {feedback.answer!r}")
        if feedback.contrast is None:
            raise ConfigurationError("binary feedback needs the contrast set T (fresh samples from the query state)")
        q, t = feedback.query.trajectories.phi, feedback.contrast.phi
        return (q, t) if feedback.answer else (t, q)

    def oracle_answer(self, query: Query, teacher: "OracleTeacher", rng: np.random.Generator) -> bool:
        """Eq. 72: positive iff the query's reward reaches the alpha quantile of the
        rewards of N fresh samples."""
        fresh = teacher.domain.sample_trajectories(query.state, teacher.n_samples, rng)
        rewards = fresh.phi @ teacher.w_star
        r_q = float(query.trajectories.phi[0] @ teacher.w_star)
        return bool(np.mean(rewards <= r_q) >= teacher.alpha)


INTERACTIONS: Registry[InteractionType] = Registry("interaction type")


def register_interaction(interaction: InteractionType, *, replace: bool = False) -> None:
    """Add an interaction type instance to :data:`INTERACTIONS` under its ``name``."""
    INTERACTIONS.register(interaction.name, interaction, replace=replace)


for _cls in (Demonstration, Preference, Correction, Binary):
    register_interaction(_cls())


def get_interaction(name: str) -> InteractionType:
    """The registered interaction type called ``name``."""
    return INTERACTIONS.get(name)
