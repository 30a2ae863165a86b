"""The interface of a kind of question, with a generic default for every hook.

A kind of question is one unit: :class:`InteractionType` holds its math (query space,
choice space, log probabilities, implication), its default cost, the reference to its
fast gain kernel, how a simulated teacher answers it (the oracle, the noisy teacher),
how a person answers it (a widget for the study app, a terminal prompt), and its record
columns.  Only the math is abstract; every other hook has a generic default for a
finite choice set, so a new type works before it writes any of them:

- cost: :attr:`default_cost` (``--costs`` overrides it);
- gains: the dense formula of Eq. 9 from :meth:`log_probabilities` (:attr:`gain_kernel`
  names a faster kernel, a ``"module:attr"`` reference the acquisition layer resolves);
- the oracle: the most likely choice under ``w*`` by the type's own model at the paper's
  beta (:meth:`oracle_answer`);
- noise: Boltzmann sampling from the type's own log probabilities at the teacher's beta,
  or an error rate with a uniformly random wrong choice (:meth:`noisy_answer`);
- a person: the shown trajectories with one button per choice, labelled by
  :meth:`choice_labels` (:attr:`widget`, :meth:`parse_answer`, :meth:`parse_text`);
- records: :meth:`answer_columns` and :meth:`describe_answer`.

Hooks that need a teacher take it as an argument and use only what every simulated
teacher has: ``teacher.w_star``, ``teacher.domain``, ``teacher.stats`` and, for the
paper's oracle answers, ``teacher.own_samples(query, purpose, rng, attempt)`` (the
oracle's own sample sets T').  Nothing here imports a teacher.
"""

from __future__ import annotations

import math
import zlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from inquire_opt.core.response import reward_matrix
from inquire_opt.core.types import Feedback, Query, Trajectory, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_CONFIG

if TYPE_CHECKING:  # pragma: no cover
    from inquire_opt.core.domain import Domain

__all__ = [
    "InteractionType",
    "FeedbackContext",
    "ORACLE_BETA",
    "GENERIC_COST",
    "SAMPLE_PURPOSES",
    "purpose_key",
    "softmax_draw",
    "sigmoid",
    "expect_trajectory",
    "parse_trajectory_answer",
    "shown_rewards",
]

#: the beta at which the generic oracle takes the most likely choice: the paper's learner's
ORACLE_BETA = float(PAPER_CONFIG["beta"])
#: the cost of a type that names none: the paper's cost of a preference (footnote 2)
GENERIC_COST = 10.0
#: the most queries :meth:`InteractionType.position` searches for a tuple index
POSITION_SEARCH = 100_000
#: the widget of a finite choice set (the study app resolves the reference)
CHOICE_WIDGET = "inquire_opt.teach.widgets:CHOICE"

#: what an oracle sample set T' is for -> its place in the seed key of the run's common sets;
#: the built-in types add theirs (:attr:`InteractionType.sample_purposes`)
SAMPLE_PURPOSES: dict[str, int] = {}


def purpose_key(purpose: str) -> int:
    """The seed-key integer of a sample-set purpose: the registered one, else a stable
    hash (>= 16, so it never meets a built-in purpose)."""
    if purpose in SAMPLE_PURPOSES:
        return SAMPLE_PURPOSES[purpose]
    return 16 + zlib.crc32(str(purpose).encode()) % (2**31)


def sigmoid(x: float) -> float:
    """``1 / (1 + e^-x)`` without overflow."""
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


def softmax_draw(values: np.ndarray, beta: float, rng: np.random.Generator) -> int:
    """An index drawn with probabilities ``softmax(beta * values)`` (uniform at beta = 0)."""
    z = beta * np.asarray(values, dtype=float)
    z -= z.max()
    p = np.exp(z)
    return int(rng.choice(len(p), p=p / p.sum()))


def parse_trajectory_answer(kind: str, saved: Mapping[str, Any], person: Any) -> Trajectory:
    """A person's trajectory answer: ``{"controls": ...}`` made by ``person.make``, or
    ``{"alternative": i}``, one of ``person.alternatives()`` (raises ValueError otherwise)."""
    if len(saved) == 1 and "controls" in saved:
        made: Trajectory = person.make(saved["controls"])
        return made
    if len(saved) == 1 and "alternative" in saved:
        i = saved["alternative"]
        if isinstance(i, bool) or not isinstance(i, int):
            raise ValueError(f"alternative must be an integer, got {i!r:.40}")
        alts = person.alternatives()
        if alts is None or not 0 <= i < len(alts):
            raise ValueError(f"alternative {i} does not exist")
        chosen: Trajectory = alts[i]
        return chosen
    raise ValueError(f'a {kind} answer is {{"controls": ...}} or {{"alternative": i}}')


def expect_trajectory(answer: Any, kind: str) -> Trajectory:
    if not isinstance(answer, Trajectory):
        raise ConfigurationError(f"a {kind} answer must be a Trajectory, got {type(answer).__name__}")
    return answer


class FeedbackContext:
    """What :meth:`InteractionType.make_feedback` may use besides the query and the answer.

    Calling it draws N fresh samples T from the query state (``resample()``, as binary
    feedback judged against fresh samples needs); ``domain`` and ``rng`` are the
    learner's (a demonstration compared with its own neighbourhood uses both)."""

    def __init__(
        self,
        resample: Callable[[], TrajectorySet],
        domain: Domain | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.resample, self.domain, self.rng = resample, domain, rng

    def __call__(self) -> TrajectorySet:
        return self.resample()


class InteractionType(ABC):
    """One kind of question.  Subclasses set ``name``, ``agent_name`` and ``query_order``
    and implement the four abstract methods; every other hook has a generic default for
    a finite choice set whose answer is the index of the choice (see the module docstring)."""

    name: ClassVar[str]
    #: name of the single-type baseline agent built from this type
    agent_name: ClassVar[str]
    #: the query order that ``gains`` and ``make_query`` share
    query_order: ClassVar[str]
    #: lambda of Eq. 10 when no cost is given for the type (must exceed 1)
    default_cost: ClassVar[float] = GENERIC_COST
    #: the fast gain kernel, ``kernel(interaction, r, workspace) -> (Q,) gains``: a callable or a
    #: ``"module:attr"`` reference; None: the dense formula from ``log_probabilities``
    gain_kernel: ClassVar[Any] = None
    #: the fast volume-removal kernel, ``kernel(interaction, r, workspace, kernel=...)``; None: dense
    volume_kernel: ClassVar[Any] = None
    #: how a person answers in the study app: a ``"module:attr"`` reference to a widget
    widget: ClassVar[Any] = CHOICE_WIDGET
    #: the question put to a person (plain words)
    prompt: ClassVar[str] = ""
    #: whether a person's answer edits the shown trajectory (the study app's editor starts from it)
    edits_shown: ClassVar[bool] = False
    #: whether a person can answer in the terminal (a finite choice set typed as text)
    answers_in_terminal: ClassVar[bool] = True
    #: a short noun for the kind of question, for people ("comparison", ...); default the name
    label: ClassVar[str] = ""
    #: purposes of the oracle's sample sets T' this type draws -> their seed-key integers
    sample_purposes: ClassVar[Mapping[str, int]] = {}
    #: noise parameters beyond model, beta, epsilon and skip: name -> (default, low, high, models using it)
    noise_parameters: ClassVar[
        Mapping[str, tuple[float, float, float] | tuple[float, float, float, tuple[str, ...]]]
    ] = {}
    #: agent options this type takes (agent option name -> constructor keyword), see :meth:`configured`
    learner_options: ClassVar[Mapping[str, str]] = {}
    #: whether a domain offers the type to INQUIRE by default (``Domain.interactions``); a type
    #: beyond the paper's four that ships with inquire-opt is asked only when named
    offered_by_default: ClassVar[bool] = True

    # ------------------------------------------------------------------ the math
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

    def applies_to(self, domain: Domain) -> bool:
        """Whether ``domain`` can be asked this type (a domain opts out by naming the
        type in ``excluded_interactions``; a type may refuse domains it cannot serve)."""
        return True

    def make_feedback(self, query: Query, answer: Any, context: FeedbackContext) -> Feedback | list[Feedback]:
        """Feedback from the learner's side (one item, or a list of likelihood terms, as a
        ranking's); ``context()`` draws fresh samples T from the query state, ``context.domain``
        and ``context.rng`` are the learner's."""
        return Feedback(query=query, answer=answer)

    def check_samples(self, n: int) -> None:
        if n < 2:
            raise ConfigurationError(f"{self.name} queries need N >= 2 sampled trajectories, got N={n}")

    # ------------------------------------------------------------------ learner options
    def configured(self, options: Mapping[str, Any]) -> InteractionType:
        """This type with the agent options it declares in :attr:`learner_options` applied
        (None values are ignored): ``self`` when none applies, else a new instance."""
        kwargs = {key: options[opt] for opt, key in self.learner_options.items() if options.get(opt) is not None}
        return self.with_options(**kwargs) if kwargs else self

    def with_options(self, **kwargs: Any) -> InteractionType:
        """A new instance with these constructor keywords (the others as this one's)."""
        raise ConfigurationError(f"the {self.name} type takes no options, got {sorted(kwargs)}")

    @property
    def asks_once_per_state(self) -> bool:
        """Whether a state answered once should not be asked this type again (the teacher
        would give the same answer): off by default."""
        return False

    # ------------------------------------------------------------------ one query's choices
    def position(self, query: Query) -> int:
        """The query's position in ``query_order``: its ``index`` when that is an integer, else
        (a tuple index) found among ``make_query(q, samples)`` for q in query order (up to
        ``POSITION_SEARCH`` queries; a type with more overrides this)."""
        index = query.index
        if isinstance(index, (int, np.integer)) and not isinstance(index, (bool, np.bool_)):
            return int(index)
        if isinstance(index, tuple) and query.samples is not None:
            n = len(query.samples)
            total = self.num_queries(n)
            if total <= POSITION_SEARCH:
                table = self.__dict__.setdefault("_positions", {})
                if n not in table:
                    table[n] = {self.make_query(q, query.samples).index: q for q in range(total)}
                if index in table[n]:
                    found: int = table[n][index]
                    return found
        raise ConfigurationError(
            f"the generic hooks of the {self.name} type need the query's index in query_order (got {index!r}): "
            "make_query should set index to the query's position (or a tuple found among its queries), "
            "or override position()"
        )

    def query_log_probabilities(self, query: Query, r: np.ndarray) -> np.ndarray:
        """log P(c | this query, w) as (C, M), from R (N, M) of the query's sample set T."""
        rows: np.ndarray = np.asarray(self.log_probabilities(r), dtype=float)[self.position(query)]
        return rows

    def query_rewards(self, query: Query, w: np.ndarray, beta: float) -> np.ndarray:
        """R (N, 1) of the query's sample set T under one weight vector ``w``."""
        if query.samples is None:
            raise ConfigurationError(
                f"the generic hooks of the {self.name} type need the query's sample set: "
                "make_query should pass samples=... to Query"
            )
        return reward_matrix(query.samples.phi, np.asarray(w, dtype=float)[None, :], beta)

    def n_choices(self, query: Query) -> int:
        """The number of choices C of ``query``."""
        return int(
            self.query_log_probabilities(query, self.query_rewards(query, np.zeros(query.trajectories.dim), 0.0)).shape[
                0
            ]
        )

    def answer_of_choice(self, query: Query, choice: int) -> Any:
        """The answer meaning choice ``choice`` (default: the index itself)."""
        return int(choice)

    def choice_of_answer(self, query: Query, answer: Any) -> int:
        """The choice index of ``answer`` (the inverse of :meth:`answer_of_choice`)."""
        if isinstance(answer, (bool, np.bool_)) or not isinstance(answer, (int, np.integer)):
            raise ConfigurationError(f"a {self.name} answer is the index of a choice, got {answer!r:.60}")
        if not 0 <= int(answer) < self.n_choices(query):
            raise ConfigurationError(f"a {self.name} answer is a choice 0 .. {self.n_choices(query) - 1}, got {answer}")
        return int(answer)

    def choice_labels(self, query: Query) -> list[str]:
        """What each choice says, for people (buttons, the terminal, records)."""
        n = self.n_choices(query)
        if n == len(query.trajectories):
            return [f"Option {chr(65 + c) if c < 26 else c + 1}" for c in range(n)]
        return [f"Choice {c + 1}" for c in range(n)]

    # ------------------------------------------------------------------ simulated teachers
    def oracle_answer(self, teacher: Any, query: Query, rng: np.random.Generator) -> Any:
        """The noise-free answer of a teacher who knows ``w*``: the most likely choice by the
        type's own model at ``ORACLE_BETA`` (ties go to the first choice)."""
        log_p = self.query_log_probabilities(query, self.query_rewards(query, teacher.w_star, ORACLE_BETA))
        return self.answer_of_choice(query, int(np.argmax(log_p[:, 0])))

    def noisy_answer(self, teacher: Any, query: Query, rng: np.random.Generator, noise: Any) -> tuple[bool, Any]:
        """``(same as the oracle's?, answer)`` under ``noise`` (``noise.model`` "boltzmann":
        a draw from the type's own probabilities at ``noise.beta``; "error": with probability
        ``noise.epsilon`` a uniformly random choice other than the oracle's)."""
        right = self.choice_of_answer(query, self.oracle_answer(teacher, query, rng))
        if noise.model == "boltzmann":
            log_p = self.query_log_probabilities(query, self.query_rewards(query, teacher.w_star, noise.beta))[:, 0]
            c = softmax_draw(log_p, 1.0, rng)
        else:
            if rng.random() >= noise.epsilon:
                return True, self.answer_of_choice(query, right)
            others = [c for c in range(self.n_choices(query)) if c != right]
            c = others[int(rng.integers(len(others)))] if others else right
        return c == right, self.answer_of_choice(query, c)

    def check_noise(self, noise: Any, teacher: Any) -> None:
        """Raise if ``noise`` cannot be applied to this type for ``teacher``."""

    # ------------------------------------------------------------------ people
    def parse_answer(self, saved: Mapping[str, Any], query: Query, person: Any) -> Any:
        """The learner's answer from a person's saved answer (the study app's request body
        without its query number); ``person`` offers ``make(controls)`` and ``alternatives()``.
        Raises :class:`ValueError` with a message for the person when the answer is refused."""
        if set(saved) != {"choice"}:
            raise ValueError(f'a {self.label or self.name} answer is {{"choice": i}}')
        choice = saved["choice"]
        n = self.n_choices(query)
        if isinstance(choice, bool) or not isinstance(choice, int) or not 0 <= choice < n:
            raise ValueError(f"choice {choice!r:.40} does not exist: pick 0 .. {n - 1}")
        return self.answer_of_choice(query, choice)

    def parse_text(self, text: str, query: Query) -> Any:
        """The answer from a line typed in the terminal (default: a choice's number, 1 .. C)."""
        n = self.n_choices(query)
        try:
            choice = int(text.strip()) - 1
        except ValueError:
            raise ValueError(f"type a number 1 .. {n}") from None
        if not 0 <= choice < n:
            raise ValueError(f"type a number 1 .. {n}")
        return self.answer_of_choice(query, choice)

    def describe_answer(self, query: Query, answer: Any) -> str:
        """The answer in words (records of people's sessions, the terminal)."""
        if isinstance(answer, Trajectory):
            return "a trajectory with features " + ", ".join(f"{v:.3g}" for v in answer.phi)
        return self.choice_labels(query)[self.choice_of_answer(query, answer)]

    def answer_columns(self, query: Query, answer: Any) -> dict[str, Any]:
        """The record columns of an answer: ``answer`` (an index or a bool as an int) and
        ``answer_phi`` (a trajectory's features)."""
        if isinstance(answer, Trajectory):
            return {"answer": None, "answer_phi": np.asarray(answer.phi, dtype=float).ravel().tolist()}
        if isinstance(answer, (bool, np.bool_, int, np.integer)):
            return {"answer": int(answer), "answer_phi": None}
        return {"answer": None, "answer_phi": None}

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def shown_rewards(query: Query, w: np.ndarray) -> np.ndarray:
    """The rewards ``phi . w`` of the query's shown trajectories."""
    rewards: np.ndarray = query.trajectories.phi @ np.asarray(w, dtype=float)
    return rewards
