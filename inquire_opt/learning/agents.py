"""Agents: INQUIRE over any set of interaction types, the single-type baselines, DemPref.

An agent owns Algorithm 1's loop state (the feedback so far and the belief)
and is handed its parts: the domain to sample trajectories from, the
interaction types, optional costs, a belief sampler, and the acquisition
function that scores queries (:mod:`inquire_opt.acquisition`; expected information gain by
default).  ``select`` is Algorithm 2 (every type's best query by the
acquisition, then the type by Eq. 10); ``learn`` turns the teacher's answer
into feedback and updates the belief.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from inquire_opt._arrays import same_array
from inquire_opt._validate import generator, positive_int
from inquire_opt.acquisition.base import Acquisition, get_acquisition
from inquire_opt.acquisition.information_gain import GainWorkspace, reward_matrix
from inquire_opt.core.costs import cost_of, validate_costs
from inquire_opt.core.domain import Domain
from inquire_opt.core.interactions import INTERACTIONS, FeedbackContext, InteractionType, get_interaction
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import SKIP, Belief, Feedback, Query, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agent_registry import (  # the named agents (re-exported: their import path is here)
    AGENTS,
    DEMPREF_TYPES,
    AgentSpec,
    agent_names,
    agent_spec,
    agent_types,
    applicable_agents,
)
from inquire_opt.learning.asking import asking_options  # the asking options of every agent (re-exported)
from inquire_opt.learning.beliefs import BeliefSampler, make_belief_sampler
from inquire_opt.learning.rationality import TypeBetas

__all__ = [  # noqa: F822 (DemPrefAgent: the module __getattr__ imports it when asked for)
    "Selection",
    "InquireAgent",
    "DemPrefAgent",
    "AgentSpec",
    "AGENTS",
    "agent_names",
    "agent_spec",
    "applicable_agents",
    "agent_types",
    "DEMPREF_TYPES",
    "make_agent",
    "asking_options",
]


@dataclass(frozen=True, eq=False)
class Selection:
    """The chosen query, its acquisition ``value`` and its ``score`` (Eq. 10: the value
    divided by the log of the type's cost, or the value itself without costs), and the
    best acquisition value each considered type offered (``values``).

    ``acquisition`` names what the values are: with the default ``"information-gain"`` the
    expected information gain of Eq. 9, with ``"volume-removal"`` (DemPref) the volume removed."""

    query: Query
    value: float
    score: float
    values: dict[str, float] = field(default_factory=dict)
    acquisition: str = "information-gain"


class InquireAgent:
    """INQUIRE (Algorithms 1 and 2) over ``interactions``.

    Every type's queries are scored by ``acquisition`` (a name in
    :data:`acquisition.ACQUISITIONS` or an :class:`acquisition.Acquisition`;
    expected information gain by default) and its best query kept.  With
    ``costs`` the type maximising ``score / log(cost)`` is asked (Eq. 10; costs
    must exceed 1; a type without a given cost costs its ``default_cost``); without,
    the plain maximum.  A single-type agent is this class with one interaction type.

    ``type_options``: options of the interaction types, by the names the types declare
    (:attr:`InteractionType.learner_options`), applied to every type that takes them: the
    demonstration's ``demonstration_contrast``, ``repeat_demonstrations``, ``n_neighbours``
    and ``neighbour_scale``, the binary feedback's ``binary_update`` and ``binary_contrast``
    (see :class:`~inquire_opt.core.interactions.Demonstration` and
    :class:`~inquire_opt.core.interactions.Binary`), or a plugin type's own; an option of a
    type the agent does not ask is ignored, an option no registered type declares is an error.  ``betas``: a beta per type in the likelihood and
    the gain, or ``"estimate"`` (:mod:`~inquire_opt.learning.rationality`).

    A teacher may decline a question (:data:`~inquire_opt.core.types.SKIP`): :meth:`learn`
    then records the skip (``skips``) and leaves the belief as it was.
    """

    def __init__(
        self,
        domain: Domain,
        interactions: Sequence[str],
        *,
        costs: Mapping[str, float] | None = None,
        n_trajectories: int = 1000,
        n_weights: int = 100,
        beta: float = 20.0,
        belief_sampler: str | BeliefSampler = "restarts",
        name: str = "inquire",
        workspace: GainWorkspace | None = None,
        gain_precision: str = "float32-screened",
        acquisition: str | Acquisition = "information-gain",
        betas: Mapping[str, float] | str | None = None,
        **type_options: Any,
    ) -> None:
        self.acquisition = get_acquisition(acquisition)  # unknown name: error with close matches
        if not interactions:
            raise ConfigurationError("an agent needs at least one interaction type")
        types = [get_interaction(i) for i in interactions]
        known = {opt for t in types for opt in t.learner_options}
        known |= {opt for n in INTERACTIONS for opt in INTERACTIONS.get(n).learner_options}
        unknown = sorted(set(type_options) - known)  # options of types the agent does not ask are ignored
        if unknown:
            hint = difflib.get_close_matches(unknown[0], sorted(known), n=2, cutoff=0.5)
            raise ConfigurationError(
                f"unknown agent option {unknown[0]!r}"
                + (f"; did you mean {' or '.join(map(repr, hint))}?" if hint else "")
                + f" (the agent's own: costs, n_trajectories, n_weights, beta, belief_sampler, acquisition, "
                f"betas; the interaction types': {', '.join(sorted(known))})"
            )
        types = [t.configured(type_options) for t in types]  # the learner's own variant of each type
        unsupported = [t.name for t in types if t.name not in domain.supported_interactions]
        if unsupported:
            raise ConfigurationError(
                f"{domain.name} does not offer {unsupported}; it offers {list(domain.supported_interactions)}"
            )
        domain.check_sample_count(n_trajectories)
        positive_int("the number of weight samples M", n_weights, 1)
        if not (math.isfinite(beta) and beta >= 0):
            raise ConfigurationError(f"beta must be finite and >= 0, got {beta}")
        if costs is not None:
            costs = validate_costs(costs)
            costs = {t.name: cost_of(costs, t) for t in types}
        self.name = name
        self.domain = domain
        self.types = types
        self.costs = costs
        self.n_trajectories = int(n_trajectories)
        self.n_weights = int(n_weights)
        self.beta = float(beta)
        self.betas = TypeBetas(self.beta, betas, [t.name for t in types])
        self.belief_sampler = make_belief_sampler(belief_sampler)
        # the gains in float32, the decision in float64 (every record as float64 selection's);
        # gain_precision="float64" computes every gain in float64
        self.workspace = workspace or GainWorkspace(precision=gain_precision)
        exact = self.workspace.precision == "float64"
        self.exact_workspace = self.workspace if exact else GainWorkspace(precision="float64")
        self.belief: Belief | None = None
        self.feedback: list[Feedback] = []
        self.skips: list[Query] = []
        self._packed = FeedbackSet.from_sets([], self.beta)

    @property
    def interactions(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.types)

    def reset(self, rng: np.random.Generator, *, initial: Belief | None = None) -> Belief:
        """Forget all feedback; the belief becomes ``initial`` (M samples of this agent's
        dimension) or, without it, M uniform samples drawn from ``rng``."""
        generator("reset(rng)", rng)
        self.feedback = []
        self.skips = []
        self._packed = FeedbackSet.from_sets([], self.beta)
        if initial is None:
            initial = Belief.uniform(self.domain.dim, self.n_weights, rng)
        elif initial.dim != self.domain.dim or initial.size != self.n_weights:
            raise ConfigurationError(
                f"initial belief has {initial.size} samples of dimension {initial.dim}; the agent needs "
                f"{self.n_weights} of dimension {self.domain.dim}"
            )
        self.belief = initial
        self.betas.reset(rng, self.domain.dim)
        self._answered: dict[str, list[Any]] = {}
        return self.belief

    def _may_ask(self, kind: InteractionType, state: Any) -> bool:
        """Whether ``kind`` may be asked from ``state`` (a type asked once per state is not
        asked again from a state it was answered from)."""
        if not kind.asks_once_per_state:
            return True
        return not any(s is state or same_array(s, state) for s in self._answered.get(kind.name, ()))

    def candidate_types(self) -> list[InteractionType]:
        """The interaction types ``select`` considers now (all of them; subclasses may narrow)."""
        return list(self.types)

    def select(self, state: Any, rng: np.random.Generator, *, samples: TrajectorySet | None = None) -> Selection:
        """Algorithm 2: sample T from ``state``, then the best (type, query).

        ``samples``: the sample set T to query over instead of drawing N from
        ``state`` (e.g. one set shared by every agent compared on a state).
        """
        generator("select(state, rng)", rng)
        if self.belief is None:
            raise ConfigurationError("call reset(rng) before select()")
        if samples is None:
            samples = self.domain.sample_trajectories(state, self.n_trajectories, rng)
        elif not isinstance(samples, TrajectorySet):
            raise ConfigurationError(f"samples must be a TrajectorySet, got {type(samples).__name__}")
        best: tuple[float, float, Any, int] | None = None
        values: dict[str, float] = {}
        for t, v in self.type_values(state, samples, rng):
            k = int(np.argmax(v))
            values[t.name] = float(v[k])
            score = self.type_score(t.name, v[k])
            if best is None or score > best[0]:
                best = (float(score), float(v[k]), t, k)
        score, value, t, k = best  # type: ignore[misc]
        return Selection(
            query=t.make_query(k, samples), value=value, score=score, values=values, acquisition=self.acquisition.name
        )

    def type_values(
        self,
        state: Any,
        samples: TrajectorySet,
        rng: np.random.Generator,
        omega: np.ndarray | None = None,
        *,
        exact: bool = False,
    ) -> Iterator[tuple[Any, np.ndarray]]:
        """``(type, values)`` for every type that may be asked from ``state``: the acquisition
        value of each of its queries over ``samples`` (in its ``query_order``), under the
        belief's samples or ``omega`` (M, d).  ``values`` may be a reused buffer: consume it
        before the next item.  With float32 screening only the maximum and its argmax are exact
        (the other values are screening values); ``exact=True`` gives every value in float64
        (a batch ranks more than the best)."""
        if omega is None:
            if self.belief is None:
                raise ConfigurationError("call reset(rng) before type_values()")
            omega = self.belief.omega
        r = reward_matrix(samples.phi, omega, self.beta)
        candidates = self.candidate_types()
        for t in candidates:
            if len(candidates) > 1 and not self._may_ask(t, state):
                continue  # the teacher would repeat the answer it gave from this state
            workspace = self.exact_workspace if exact else self.workspace
            yield t, self.acquisition(t, self.betas.rewards(t.name, r), workspace=workspace, rng=rng)

    def type_score(self, name: str, value: Any) -> Any:
        """Eq. 10's score of acquisition value(s) of type ``name``: the value over the log of
        the type's cost, or the value itself without costs (an array gives an array)."""
        return value / math.log(self.costs[name]) if self.costs is not None else value

    def answer_probability(self, name: str) -> float:
        """The probability that the teacher answers a question of type ``name``: 1 (the paper's
        agent assumes every question answered; :mod:`~inquire_opt.learning.answers` learns it)."""
        return 1.0

    def learn(self, query: Query, answer: Any, rng: np.random.Generator) -> Belief:
        """Add the teacher's ``answer`` to the feedback and update the belief (a skipped
        question, ``answer is SKIP``, is recorded in ``skips`` and changes nothing else)."""
        return self.learn_many([(query, answer)], rng)

    def learn_many(self, answered: Sequence[tuple[Query, Any]], rng: np.random.Generator) -> Belief:
        """Add several ``(query, answer)`` pairs (a batch), then update the belief once; skips
        are recorded in ``skips``, and a batch of skips changes no belief."""
        generator("learn(query, answer, rng)", rng)
        if self.belief is None:
            raise ConfigurationError("call reset(rng) before learn()")
        learned = False
        for query, answer in answered:
            self.observe(query, answer)
            if answer is SKIP:
                self.skips.append(query)
                continue
            interaction = query.kind  # the type that asked (an agent's own variant, e.g. its binary update)
            if interaction.asks_once_per_state:
                self._answered.setdefault(interaction.name, []).append(query.state)

            def resample(q: Query = query) -> TrajectorySet:
                return self.domain.sample_trajectories(q.state, self.n_trajectories, rng)

            context = FeedbackContext(resample, self.domain, rng)
            made = interaction.make_feedback(query, answer, context)
            for feedback in made if isinstance(made, (list, tuple)) else [made]:  # a ranking: k - 1 terms
                self.feedback.append(feedback)
                self._packed = self.betas.pack(self.feedback, self._packed)  # each type at its beta
            learned = True
        if learned:
            self.belief = self.betas.annotate(self.belief_sampler.update(self._packed, self.belief, rng))
        return self.belief

    def observe(self, query: Query, answer: Any) -> None:
        """Called with every answer (a skip too) before it is learned; the paper's agent keeps nothing."""


def make_agent(
    name: str,
    domain: Domain,
    *,
    costs: Mapping[str, float] | None = None,
    acquisition: str | Acquisition | None = None,
    interactions: Sequence[str] | None = None,
    **kwargs: Any,
) -> InquireAgent:
    """Build the agent called ``name`` for ``domain``; ``costs`` feed a weighted agent.

    ``acquisition`` scores the queries (``None``: information gain); an agent
    whose spec fixes its own acquisition (DemPref: volume removal) keeps it.
    Other keyword options go to the agent's constructor, over the spec's
    defaults (e.g. ``make_agent("dempref", domain, n_demonstrations=3)``).
    """
    spec = agent_spec(name)
    if spec.weighted and costs is None:
        raise ConfigurationError(f"agent {name!r} weighs by cost: give costs")
    options: dict[str, Any] = {**spec.options, **kwargs}
    chosen = spec.acquisition if spec.acquisition is not None else acquisition
    if chosen is not None:
        options["acquisition"] = chosen
    costs = costs if spec.weighted else None
    if spec.factory is not None and spec.interactions is not None:
        return spec.factory(domain, costs=costs, name=name, **options)  # the agent knows its own types
    types = agent_types(spec, domain, interactions)
    factory = spec.factory if spec.factory is not None else InquireAgent
    return factory(domain, interactions=types, costs=costs, name=name, **options)


def __getattr__(name: str) -> Any:
    """``DemPrefAgent`` lives in :mod:`inquire_opt.learning.dempref` (imported when asked for)."""
    if name == "DemPrefAgent":
        from inquire_opt.learning.dempref import DemPrefAgent

        return DemPrefAgent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), "DemPrefAgent"])
