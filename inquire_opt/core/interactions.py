"""The interaction types of Table 1: demonstration, preference, correction, binary.

Each type is a small class with one job: it defines its query space over the
N sampled trajectories T (and the order of its queries), its choice space, the
response log probabilities from the shared reward matrix
``R = beta * Phi @ Omega.T`` (N, M), the expected gain of each query (Eq. 9),
and the implication ``(c+, c-)`` of an answer (Table 1).  How fast each type's
gains are computed lives in the acquisition layer (blocked kernels for the
built-in types, the dense formula for any other); how a teacher answers lives
with the teacher.  Types are found by name through :data:`INTERACTIONS` (or a
``"package.module:Class"`` reference); registering a fifth type needs no edit
anywhere else.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, Callable, ClassVar

import numpy as np

from inquire_opt.core import response as _response
from inquire_opt.errors import ConfigurationError, ShapeError
from inquire_opt.registry import Registry, instance_of
from inquire_opt.core.types import Feedback, Query, Trajectory, TrajectorySet

if TYPE_CHECKING:  # pragma: no cover
    from inquire_opt.core.domain import Domain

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


    @abstractmethod
    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        """The query with position ``index`` in ``query_order``."""

    @abstractmethod
    def implication(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray]:
        """Feature sets ``(c+, c-)`` of an answer (Table 1)."""

    def log_weights(self, feedback: Feedback) -> tuple[np.ndarray, np.ndarray] | None:
        """Log-weights of the rows of ``(c+, c-)`` in the likelihood, or None (all 0):
        ``P(c | w) = sum_{c+} a_t e(t) / sum_{c+ u c-} a_t e(t)`` with ``log a_t`` these."""
        return None


    def validate_query(self, query: Query) -> None:
        """Raise if ``query`` does not have the shape this type expects."""

    def applies_to(self, domain: "Domain") -> bool:
        """Whether ``domain`` can be asked this type (a domain opts out by naming the
        type in ``excluded_interactions``; a type may refuse domains it cannot serve)."""
        return True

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
    c+ = the demonstrated trajectory, c- = the query's samples T (the paper's), or
    the feedback's ``contrast`` when the learner compares the demonstration with
    other alternatives (e.g. its own neighbourhood, for near-optimal demonstrations).
    """

    name = "demonstration"
    agent_name = "demo-only"
    query_order = "a single query (index 0): the sample set T"

    def num_queries(self, n: int) -> int:
        return 1

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        return _response.demonstration_log_probabilities(r)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        if index != 0:
            raise ConfigurationError(f"a demonstration has one query (index 0), got index {index}")
        return Query(self, samples.state, samples, samples=samples, index=0)

    def implication(self, feedback: Feedback):
        demo = _expect_trajectory(feedback.answer, self.name)
        contrast = feedback.query.trajectories if feedback.contrast is None else feedback.contrast
        return demo.phi[None, :], contrast.phi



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
        return _response.preference_log_probabilities(r)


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
        return Query(self, samples.state, samples.take([i, j]), samples=samples, index=(i, j))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 2:
            raise ShapeError(f"a preference query shows 2 trajectories, got {len(query.trajectories)}")

    def implication(self, feedback: Feedback):
        choice = feedback.answer
        if isinstance(choice, (bool, np.bool_)) or choice not in (0, 1):
            raise ConfigurationError(f"a preference answer is 0 or 1 (the chosen trajectory), got {choice!r}")
        phi = feedback.query.trajectories.phi
        return phi[[choice]], phi[[1 - choice]]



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
        return _response.correction_log_probabilities(r)


    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        return Query(self, samples.state, samples.take([int(index)]), samples=samples, index=int(index))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 1:
            raise ShapeError(f"a correction query shows 1 trajectory, got {len(query.trajectories)}")

    def implication(self, feedback: Feedback):
        corrected = _expect_trajectory(feedback.answer, self.name)
        return corrected.phi[None, :], feedback.query.trajectories.phi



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

    The oracle's threshold answer (Eq. 72) is a third model; neither matches it exactly.
    """

    UPDATES = ("mean", "softmax")
    CONTRASTS = ("query", "fresh")

    def __init__(self, update: str = "mean", contrast: str = "query") -> None:
        if update not in self.UPDATES:
            raise ConfigurationError(f"binary update must be one of {', '.join(self.UPDATES)}, got {update!r}")
        if contrast not in self.CONTRASTS:
            raise ConfigurationError(f"binary contrast must be one of {', '.join(self.CONTRASTS)}, got {contrast!r}")
        self.update = update
        self.contrast = contrast

    name = "binary"
    agent_name = "binary-only"
    query_order = "query trajectories q = 0 .. N-1 of T"

    def num_queries(self, n: int) -> int:
        return n

    def log_probabilities(self, r: np.ndarray) -> np.ndarray:
        self.check_samples(r.shape[0])
        return _response.binary_log_probabilities(r)

    def make_query(self, index: int, samples: TrajectorySet) -> Query:
        return Query(self, samples.state, samples.take([int(index)]), samples=samples, index=int(index))

    def validate_query(self, query: Query) -> None:
        if len(query.trajectories) != 1:
            raise ShapeError(f"a binary query shows 1 trajectory, got {len(query.trajectories)}")

    def make_feedback(self, query: Query, answer: Any, resample: Callable[[], TrajectorySet]) -> Feedback:
        if self.contrast == "fresh":
            return Feedback(query=query, answer=answer, contrast=resample())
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

    def implication(self, feedback: Feedback):
        if not isinstance(feedback.answer, (bool, np.bool_)):
            raise ConfigurationError(f"a binary answer is a bool, got {feedback.answer!r}")
        if feedback.contrast is None:
            raise ConfigurationError("binary feedback needs its contrast set (T \\ q, or fresh samples from the query state)")
        q, t = feedback.query.trajectories.phi, feedback.contrast.phi
        return (q, t) if feedback.answer else (t, q)

    def log_weights(self, feedback: Feedback):
        """``update="mean"``: the rows of T weigh ``-log |T|`` (their mean, Eq. 63), q weighs 0."""
        if self.update == "softmax":
            return None
        n = len(feedback.contrast.phi)
        q, t = np.zeros(1), np.full(n, -math.log(n))
        return (q, t) if feedback.answer else (t, q)

    def __repr__(self) -> str:
        return f"Binary(update={self.update!r}, contrast={self.contrast!r})"



def _as_interaction(obj: Any, reference: str) -> InteractionType:
    """What an interaction-type reference names: an instance, or a class to instantiate.
    The type is also registered under its own ``name`` (queries, costs and teachers
    know types by name)."""
    obj = instance_of(InteractionType)(obj, reference)
    if obj.name not in INTERACTIONS:
        INTERACTIONS.register(obj.name, obj)
    registered = INTERACTIONS.get(obj.name)
    return registered if type(registered) is type(obj) else obj


INTERACTIONS: Registry[InteractionType] = Registry(
    "interaction type", group="inquire_opt.interactions", coerce=_as_interaction
)


def register_interaction(interaction: InteractionType, *, replace: bool = False) -> None:
    """Add an interaction type instance to :data:`INTERACTIONS` under its ``name``."""
    INTERACTIONS.register(interaction.name, interaction, replace=replace)


for _cls in (Demonstration, Preference, Correction, Binary):
    register_interaction(_cls())


def get_interaction(name: str) -> InteractionType:
    """The registered interaction type called ``name``."""
    return INTERACTIONS.get(name)
