"""Asking what will be answered: a belief about how likely the teacher answers each type.

People decline questions they find hard (corrections far more than binary ones), and a
declined question costs its time and teaches nothing.  :class:`AnswerModel` keeps, for each
interaction type i, a Beta posterior over the probability ``p_i`` that the teacher answers
a question of that type: a prior ``Beta(a0, b0)`` with mean ``prior`` and strength
``strength`` (``a0 = prior * strength``, ``b0 = (1 - prior) * strength``: ``strength``
pseudo-questions), then ``a += 1`` for every answer and ``b += 1`` for every skip.  ``p_i``
is the posterior mean ``a / (a + b)``.

:class:`AnswerAwareAgent` is INQUIRE choosing the type by the expected gain of asking,
the gain times the probability of an answer (a skip teaches nothing):

    plain:           argmax_i p_i * gain_i
    cost-weighted:   argmax_i p_i * gain_i / log(lambda_i)     (Eq. 10 with p_i)

and the queries within a type as INQUIRE does (``p_i`` is one number per type).  A skip
updates the Beta posterior of its type and changes no belief over ``w``.

Registered agents: ``inquire-answers`` (plain) and ``inquire-weighted-answers``
(cost-weighted), sharing the random streams of ``inquire`` and ``inquire-weighted`` (so the
teacher's skip draws are paired); the options ``answer_prior`` (default
:data:`DEFAULT_PRIOR`) and ``answer_strength`` (default :data:`DEFAULT_STRENGTH`) go through
``agent_options``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from numpy.random import Generator

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import SKIP, Belief, Query
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import AgentSpec, InquireAgent

__all__ = [
    "AnswerModel",
    "AnswerAwareAgent",
    "DEFAULT_PRIOR",
    "DEFAULT_STRENGTH",
    "INQUIRE_ANSWERS",
    "INQUIRE_WEIGHTED_ANSWERS",
]

#: prior mean of every type's answer probability: most questions are answered
DEFAULT_PRIOR = 0.9
#: prior strength in pseudo-questions: two skips in a row halve a type's probability
DEFAULT_STRENGTH = 2.0


def _check(prior: float, strength: float) -> tuple[float, float]:
    for name, value in (("answer_prior", prior), ("answer_strength", strength)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigurationError(f"{name} must be a finite number, got {value!r}")
    if not 0.0 < prior < 1.0:
        raise ConfigurationError(f"answer_prior is a probability strictly between 0 and 1, got {prior!r}")
    if strength <= 0.0:
        raise ConfigurationError(f"answer_strength (pseudo-questions of the Beta prior) must be > 0, got {strength!r}")
    return float(prior), float(strength)


class AnswerModel:
    """A Beta posterior per interaction type over the probability of an answer (see the
    module docstring)."""

    def __init__(
        self, types: Iterable[str], *, prior: float = DEFAULT_PRIOR, strength: float = DEFAULT_STRENGTH
    ) -> None:
        self.prior, self.strength = _check(prior, strength)
        self.types = tuple(types)
        self.reset()

    def reset(self) -> None:
        """Back to the prior."""
        a0, b0 = self.prior * self.strength, (1.0 - self.prior) * self.strength
        self.counts = {t: [a0, b0] for t in self.types}

    def update(self, name: str, answered: bool) -> None:
        """One answer (``answered``) or skip of type ``name``."""
        if name not in self.counts:
            raise ConfigurationError(f"the answer model knows the types {list(self.types)}, not {name!r}")
        self.counts[name][0 if answered else 1] += 1.0

    def probability(self, name: str) -> float:
        """The posterior mean ``a / (a + b)`` of type ``name``."""
        a, b = self.counts[name]
        return a / (a + b)

    def parameters(self, name: str) -> tuple[float, float]:
        """``(a, b)`` of type ``name``'s Beta posterior."""
        a, b = self.counts[name]
        return a, b


class AnswerAwareAgent(InquireAgent):
    """INQUIRE that weighs each type's gain by the probability that the teacher answers it
    (:class:`AnswerModel`; see the module docstring)."""

    def __init__(
        self,
        domain: Domain,
        interactions: Any,
        *,
        answer_prior: float = DEFAULT_PRIOR,
        answer_strength: float = DEFAULT_STRENGTH,
        **options: Any,
    ) -> None:
        super().__init__(domain, interactions, **options)
        self.answers = AnswerModel(self.interactions, prior=answer_prior, strength=answer_strength)

    def reset(self, rng: Generator, *, initial: Belief | None = None) -> Belief:
        self.answers.reset()
        return super().reset(rng, initial=initial)

    def type_score(self, name: str, value: Any) -> Any:
        return super().type_score(name, self.answers.probability(name) * value)

    def answer_probability(self, name: str) -> float:
        return self.answers.probability(name)

    def observe(self, query: Query, answer: Any) -> None:
        self.answers.update(query.interaction, answer is not SKIP)


def _spec(weighted: bool) -> AgentSpec:
    base = "inquire-weighted" if weighted else "inquire"
    how = "p_i * gain_i / log(cost_i)" if weighted else "p_i * gain_i"
    return AgentSpec(
        f"{base}-answers",
        None,
        weighted,
        f"INQUIRE choosing the type by {how}, p_i a Beta posterior of the teacher answering type i",
        factory=AnswerAwareAgent,
        stream=base,
    )


#: the registered agents (``learning.agent_registry`` registers them by reference)
INQUIRE_ANSWERS, INQUIRE_WEIGHTED_ANSWERS = _spec(False), _spec(True)
