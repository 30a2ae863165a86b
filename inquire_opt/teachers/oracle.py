"""The oracle of Appendix B.2: a teacher that knows ``w*`` exactly.

How the oracle answers a kind of question lives with the type
(:meth:`InteractionType.oracle_answer`: the paper's answers for its four types, the most
likely choice under ``w*`` for any other); the oracle owns what the answers draw on: its
own sample sets T' (:meth:`OracleTeacher.own_samples`, common to the agents of a run) and
its options (``alpha``, ``demonstration``, the rejection-sampling budget).
:meth:`OracleTeacher.register_answer` still overrides a type's answer by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.domain import Domain
from inquire_opt.core.interactions import correction_candidates, purpose_key
from inquire_opt.core.teacher import TEACHERS, Teacher
from inquire_opt.core.types import Query, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import Registry

__all__ = ["OracleTeacher", "ORACLE_ANSWERS", "CommonSamples", "correction_candidates", "oracle_like"]

#: interaction-type name -> ``answer(teacher, query, rng)``: answers that override the type's own
#: :meth:`~inquire_opt.core.interactions.InteractionType.oracle_answer` (empty unless registered)
ORACLE_ANSWERS: Registry[Callable[[OracleTeacher, Query, np.random.Generator], Any]] = Registry("oracle answer")


class CommonSamples:
    """The oracle's uniform sample sets T' of one learning run, common to the run's agents.

    The set for the oracle's ``k``-th answer (query index k = 1..K), ``purpose``
    (:func:`~inquire_opt.core.interactions.purpose_key`) and rejection-sampling round ``attempt`` is drawn with the generator
    of ``SeedSequence(seed, spawn_key=key + (k, purpose, attempt))``: every agent's
    oracle sees the same T' at query k of the run (common random numbers, as the
    agents' own sample sets), and one oracle sees independent uniform sets at
    different queries, purposes and rounds.  (With the oracle's ``resample="state"``
    a state asked again is given the ``k`` of its first answer, so the same set.)
    ``cache`` (a dict shared by the run's units in one process) keeps the sets it
    draws when they hold at most ``max_bytes``, so the run draws each of them once;
    a hit is only used for the same state, count and domain class.
    """

    def __init__(self, seed: int, key: tuple, cache: dict | None = None, max_bytes: int = 1 << 20) -> None:
        self.seed, self.key = int(seed), tuple(int(k) for k in key)
        self.cache = cache
        self.max_bytes = int(max_bytes)

    def draw(self, domain: Domain, state: Any, n: int, k: int, purpose: str, attempt: int = 0) -> TrajectorySet:
        spawn = self.key + (int(k), purpose_key(purpose), int(attempt))
        entry = None if self.cache is None else self.cache.get((spawn, int(n), type(domain).__name__))
        if entry is not None and _same_state(entry.state, state):
            return entry
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(self.seed, spawn_key=spawn)))
        drawn = domain.sample_trajectories(state, n, rng)
        if self.cache is not None and drawn.nbytes <= self.max_bytes:
            self.cache[(spawn, int(n), type(domain).__name__)] = drawn
        return drawn


def _same_state(a: Any, b: Any) -> bool:
    if a is b:
        return True
    try:
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    except (TypeError, ValueError):  # pragma: no cover - states numpy cannot compare
        return False


class OracleTeacher(Teacher):
    """The paper's optimal oracle.

    ``n_trajectories`` is the size of the oracle's own sample set T' (Appendix B.2; in
    an experiment the run's common sets, see :meth:`share_samples`); ``alpha`` the
    quantile of Eq. 72;
    ``max_rejection_rounds`` bounds the rejection sampling of corrections
    (Eq. 69) at that many batches of ``n_trajectories`` (default: the domain's
    ``rejection_rounds``).  ``stats`` counts the answers per type and the
    corrections that fell back because too few better trajectories were found.

    ``demonstration`` chooses how a demonstration is produced:

    - ``"samples"`` (the default, the paper's Eq. 68): the best trajectory under
      ``w*`` of the oracle's own fresh uniform sample set T' from the query state;
    - ``"query"``: the best under ``w*`` of the query's own sample set T (the learner's),
      so the demonstration is one of the alternatives its likelihood compares it with;
    - ``"optimal"``: the domain optimiser's trajectory (IPOPT on the linear
      system, the cross-entropy method on the lander).  A true optimum can lie
      far outside the learner's sample set T: on a system where it beats every
      sample in every feature, ``P(demo | w)`` against T is near 1 on a large cap
      of the sphere and the demonstration teaches almost nothing (see DESIGN.md).

    ``resample`` chooses when T' is drawn anew (for every purpose: the demonstration's
    set, the binary threshold's, the rejection-sampling rounds'):

    - ``"state"`` (the default, the paper's: T' is "resampled for each query state",
      Appendix B.2): once per query state, so a state asked again gets the same T', and
      in the static-state condition every demonstration is the same trajectory (the
      paper's demo-only agent is much weaker there than with a changing state: 4.26
      against 2.10 distance AUC on the linear system, 3.35 against 1.91 on the lander);
    - ``"query"``: a fresh T' at every answer, also when the state repeats.

    A domain without a state (parameter estimation) has no query state to repeat: there
    every answer draws a fresh T' either way.
    """

    #: how a demonstration is produced (see the class docstring)
    DEMONSTRATIONS = ("samples", "query", "optimal")
    #: when T' is drawn anew (see the class docstring)
    RESAMPLE = ("state", "query")

    name: ClassVar[str] = "oracle"

    def __init__(
        self,
        domain: Domain,
        w_star: np.ndarray,
        *,
        n_trajectories: int = 1000,
        alpha: float = 0.75,
        max_rejection_rounds: int | None = None,
        demonstration: str = "samples",
        resample: str = "state",
    ) -> None:
        if w_star is None:
            raise ConfigurationError("the oracle needs the ground truth w_star")
        super().__init__(domain, w_star)
        if not 0.0 < alpha < 1.0:
            raise ConfigurationError(f"alpha must lie in (0, 1), got {alpha}")
        domain.check_sample_count(n_trajectories)
        rounds = domain.rejection_rounds if max_rejection_rounds is None else max_rejection_rounds
        self.max_rejection_rounds = positive_int("max_rejection_rounds", rounds, 1)
        self.n_trajectories = int(n_trajectories)
        self.alpha = float(alpha)
        if demonstration not in self.DEMONSTRATIONS:
            raise ConfigurationError(
                f"oracle option demonstration must be one of {', '.join(self.DEMONSTRATIONS)}, got {demonstration!r}"
            )
        self.demonstration = demonstration
        if resample not in self.RESAMPLE:
            raise ConfigurationError(
                f"oracle option resample must be one of {', '.join(self.RESAMPLE)}, got {resample!r}"
            )
        self.resample = resample
        #: (state, first answer index, seed) of every state answered from, for ``resample="state"``
        self._visits: list[tuple[Any, int, int | None]] = []
        self._kept: dict = {}  # (purpose, attempt) -> T' of the slot ``_kept_for`` (an answer or a state)
        self._kept_for: tuple | None = None
        self.common: CommonSamples | None = None
        self.answers = 0

    def share_samples(self, common: CommonSamples | None) -> None:
        """Draw T' from ``common`` (the run's common sample sets; the n-th answer uses
        query index n) instead of the ``rng`` given to :meth:`answer`; ``None`` undoes it."""
        self.common = common

    def own_samples(self, query: Query, purpose: str, rng: np.random.Generator, attempt: int = 0) -> TrajectorySet:
        """A uniform sample set T' of ``n_trajectories`` from the query's state: the run's
        common set for this answer (:meth:`share_samples`), else drawn from ``rng``.  Asked
        again for the same purpose and round, it returns the same set: within one answer, and
        with ``resample="state"`` whenever the state repeats (the latest state's sets are kept)."""
        k, seed = self.answers, None
        slot: tuple = ("answer", self.answers)
        if self.resample == "state" and self.domain.has_state:  # the set of the state's first answer
            index = next((i for i, v in enumerate(self._visits) if _same_state(v[0], query.state)), None)
            if index is None:
                index = len(self._visits)
                self._visits.append(
                    (query.state, self.answers, None if self.common is not None else int(rng.integers(2**63)))
                )
            _, k, seed = self._visits[index]
            slot = ("state", index)
        if self._kept_for != slot:
            self._kept, self._kept_for = {}, slot
        if (purpose, attempt) not in self._kept:
            self._kept[purpose, attempt] = self._draw(query.state, k, seed, purpose, attempt, rng)
        return self._kept[purpose, attempt]

    def _draw(self, state, k: int, seed: int | None, purpose: str, attempt: int, rng) -> TrajectorySet:
        if self.common is not None:
            return self.common.draw(self.domain, state, self.n_trajectories, k, purpose, attempt)
        if seed is not None:
            spawn = (purpose_key(purpose), int(attempt))
            rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=spawn)))
        return self.domain.sample_trajectories(state, self.n_trajectories, rng)

    @staticmethod
    def register_answer(interaction: str, answer: Callable, *, replace: bool = False) -> None:
        """Override the oracle's answer to the named type: ``answer(teacher, query, rng)``
        (a type's own :meth:`~inquire_opt.core.interactions.InteractionType.oracle_answer`
        is the usual place)."""
        ORACLE_ANSWERS.register(interaction, answer, replace=replace)

    def can_answer(self, interaction: str) -> bool:
        return True  # every type has an oracle answer (its own, or the generic most likely choice)

    def answer(self, query: Query, rng: np.random.Generator) -> Any:
        """The oracle's answer to ``query``: the type's own (:meth:`InteractionType.oracle_answer`)."""
        self.stats[query.interaction] += 1
        self.answers += 1
        if query.interaction in ORACLE_ANSWERS:
            return ORACLE_ANSWERS.get(query.interaction)(self, query, rng)
        return query.kind.oracle_answer(self, query, rng)


def oracle_like(teacher: Any) -> bool:
    """Whether ``teacher`` (a registered name or a class) is the oracle or a teacher built on it
    (a noisy teacher): one that takes the oracle's options and can be built for any ``w*``."""
    if isinstance(teacher, str):
        if teacher not in TEACHERS:
            return False
        teacher = TEACHERS.get(teacher)
    return isinstance(teacher, type) and issubclass(teacher, OracleTeacher)
