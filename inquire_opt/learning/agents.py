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

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from inquire_opt._arrays import same_array
from inquire_opt._validate import generator
from inquire_opt.acquisition.base import Acquisition, get_acquisition
from inquire_opt.acquisition.information_gain import GainWorkspace, reward_matrix
from inquire_opt.core.costs import cost_of, validate_costs
from inquire_opt.core.domain import Domain
from inquire_opt.core.interactions import FeedbackContext, InteractionType, get_interaction
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import SKIP, Belief, Feedback, Query, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agent_options import (
    FLAT_OPTIONS,
    SampleSizes,
    SelectionOptions,
    TeacherModel,
    check_type_options,
    checked_option,
    group_options,
    legacy_keywords,
    resolve_options,
    type_option_names,
)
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
    "SampleSizes",
    "TeacherModel",
    "SelectionOptions",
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

    Every type's queries are scored by ``selection.acquisition`` (a name in
    :data:`acquisition.ACQUISITIONS` or an :class:`acquisition.Acquisition`;
    expected information gain by default) and its best query kept.  With
    ``costs`` the type maximising ``score / log(cost)`` is asked (Eq. 10; costs
    must exceed 1; a type without a given cost costs its ``default_cost``); without,
    the plain maximum.  A single-type agent is this class with one interaction type.

    The options come grouped (:mod:`~inquire_opt.learning.agent_options`): ``sizes``
    (:class:`SampleSizes`: N trajectories per sample set, M weight samples), ``teacher_model``
    (:class:`TeacherModel`: ``beta``, and ``betas``, a beta per type in the likelihood and the
    gain or ``"estimate"``, :mod:`~inquire_opt.learning.rationality`), ``selection``
    (:class:`SelectionOptions`: the acquisition, the gain precision, the workspace) and
    ``type_options``, the options of the interaction types by the names the types declare
    (:attr:`InteractionType.learner_options`), applied to every type that takes them: the
    demonstration's ``demonstration_contrast``, ``repeat_demonstrations``, ``n_neighbours``
    and ``neighbour_scale``, the binary feedback's ``binary_update`` and ``binary_contrast``
    (see :class:`~inquire_opt.core.interactions.Demonstration` and
    :class:`~inquire_opt.core.interactions.Binary`), or a plugin type's own; an option of a
    type the agent does not ask is ignored, an option no registered type declares is an error.
    The old flat keywords (``n_trajectories=...``, ``beta=...``, ``binary_update=...``) still
    work for one release, with a ``DeprecationWarning`` naming the grouped form.

    A teacher may decline a question (:data:`~inquire_opt.core.types.SKIP`): :meth:`learn`
    then records the skip (``skips``) and leaves the belief as it was.
    """

    def __init__(
        self,
        domain: Domain,
        interactions: Sequence[str],
        *,
        costs: Mapping[str, float] | None = None,
        sizes: SampleSizes | None = None,
        teacher_model: TeacherModel | None = None,
        selection: SelectionOptions | None = None,
        type_options: Mapping[str, Any] | None = None,
        belief_sampler: str | BeliefSampler = "restarts",
        name: str = "inquire",
        **deprecated: Any,
    ) -> None:
        self.sizes, self.teacher_model, self.selection_options, type_options = resolve_options(
            sizes, teacher_model, selection, type_options, deprecated
        )
        self.acquisition = get_acquisition(self.selection_options.acquisition)
        self.name = name
        self.domain = domain
        self.types = self._configured_types(domain, interactions, type_options)
        self.costs = self._type_costs(costs)
        self._take_sizes(domain, self.sizes)
        self.beta = self.teacher_model.beta
        self.betas = TypeBetas(self.beta, self.teacher_model.betas, [t.name for t in self.types])
        self.belief_sampler = make_belief_sampler(belief_sampler)
        self.workspace, self.exact_workspace = self._workspaces(self.selection_options)
        self.belief: Belief | None = None
        self._forget()

    def _configured_types(
        self, domain: Domain, interactions: Sequence[str], type_options: Mapping[str, Any] | None
    ) -> list[InteractionType]:
        """The learner's own variant of each of ``interactions`` (``type_options`` applied),
        which ``domain`` must offer."""
        if not interactions:
            raise ConfigurationError("an agent needs at least one interaction type")
        types = [get_interaction(i) for i in interactions]
        self.type_options = check_type_options(type_options, types)
        types = [t.configured(self.type_options) for t in types]
        unsupported = [t.name for t in types if t.name not in domain.supported_interactions]
        if unsupported:
            raise ConfigurationError(
                f"{domain.name} does not offer {unsupported}; it offers {list(domain.supported_interactions)}"
            )
        return types

    def _type_costs(self, costs: Mapping[str, float] | None) -> dict[str, float] | None:
        """Every asked type's cost (Eq. 10; a type without a given cost costs its
        ``default_cost``), or None for an unweighted agent."""
        if costs is None:
            return None
        costs = validate_costs(costs)
        return {t.name: cost_of(costs, t) for t in self.types}

    def _take_sizes(self, domain: Domain, sizes: SampleSizes) -> None:
        """N (which ``domain`` must accept) and M."""
        domain.check_sample_count(sizes.n_trajectories)
        self.n_trajectories = sizes.n_trajectories
        self.n_weights = sizes.n_weights

    @staticmethod
    def _workspaces(selection: SelectionOptions) -> tuple[GainWorkspace, GainWorkspace]:
        """The workspace the gains are computed in and a float64 one for exact values: the
        gains in float32, the decision in float64 (every record as float64 selection's);
        ``gain_precision="float64"`` computes every gain in float64."""
        workspace = selection.workspace or GainWorkspace(precision=selection.gain_precision)
        exact = workspace if workspace.precision == "float64" else GainWorkspace(precision="float64")
        return workspace, exact

    def _forget(self) -> None:
        """No feedback, no skip, no answered state."""
        self.feedback: list[Feedback] = []
        self.skips: list[Query] = []
        self._packed = FeedbackSet.from_sets([], self.beta)
        self._answered: dict[str, list[Any]] = {}

    @property
    def interactions(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.types)

    def reset(self, rng: np.random.Generator, *, initial: Belief | None = None) -> Belief:
        """Forget all feedback; the belief becomes ``initial`` (M samples of this agent's
        dimension) or, without it, M uniform samples drawn from ``rng``."""
        generator("reset(rng)", rng)
        self._forget()
        if initial is None:
            initial = Belief.uniform(self.domain.dim, self.n_weights, rng)
        elif initial.dim != self.domain.dim or initial.size != self.n_weights:
            raise ConfigurationError(
                f"initial belief has {initial.size} samples of dimension {initial.dim}; the agent needs "
                f"{self.n_weights} of dimension {self.domain.dim}"
            )
        self.belief = initial
        self.betas.reset(rng, self.domain.dim)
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
    options: Mapping[str, Any] | None = None,
    **keywords: Any,
) -> InquireAgent:
    """Build the agent called ``name`` for ``domain``; ``costs`` feed a weighted agent.

    ``acquisition`` scores the queries (``None``: the selection's, information gain by
    default); an agent whose spec fixes its own acquisition (DemPref: volume removal) keeps
    it.  ``keywords`` go to the agent's constructor: the option objects (``sizes``,
    ``teacher_model``, ``selection``, ``type_options``), ``belief_sampler``, and the agent's
    own (e.g. ``make_agent("dempref", domain, n_demonstrations=3)``, over the spec's
    default).  ``options``: flat agent options by name, as a configuration's
    ``agent_options`` gives them for this agent (:func:`group_options`), folded in last,
    after the spec's own flat options (e.g. ``inquire-betas``'s ``betas="estimate"``).
    """
    spec = agent_spec(name)
    if spec.weighted and costs is None:
        raise ConfigurationError(f"agent {name!r} weighs by cost: give costs")
    keywords = _agent_keywords(spec, keywords, options, acquisition)
    costs = costs if spec.weighted else None
    if spec.factory is not None and spec.interactions is not None:
        return spec.factory(domain, costs=costs, name=name, **keywords)  # the agent knows its own types
    types = agent_types(spec, domain, interactions)
    factory = spec.factory if spec.factory is not None else InquireAgent
    return factory(domain, interactions=types, costs=costs, name=name, **keywords)


def _agent_keywords(
    spec: AgentSpec, keywords: dict[str, Any], options: Mapping[str, Any] | None, acquisition: str | Acquisition | None
) -> dict[str, Any]:
    """The constructor keywords of ``spec``'s agent, grouped: the caller's ``keywords`` (old
    flat ones folded in with a warning) over the spec's own options, then the spec's and the
    configuration's flat option fields and type options (:func:`group_options`), then the
    acquisition (the spec's, else ``acquisition``)."""
    flat = set(FLAT_OPTIONS) | set(type_option_names())
    old = {k: keywords.pop(k) for k in list(keywords) if k in flat}
    if old:
        keywords = legacy_keywords("make_agent", old, keywords, stacklevel=4)
    own = {k: v for k, v in spec.options.items() if k not in flat}  # the agent's own options: defaults
    keywords = group_options({k: v for k, v in spec.options.items() if k in flat}, {**own, **keywords})
    keywords = group_options(options or {}, keywords)
    chosen = spec.acquisition if spec.acquisition is not None else acquisition
    if chosen is not None:
        given = keywords.get("selection")
        selection = SelectionOptions() if given is None else checked_option("selection", given)
        keywords["selection"] = replace(selection, acquisition=chosen)
    return keywords


def __getattr__(name: str) -> Any:
    """``DemPrefAgent`` lives in :mod:`inquire_opt.learning.dempref` (imported when asked for)."""
    if name == "DemPrefAgent":
        from inquire_opt.learning.dempref import DemPrefAgent

        return DemPrefAgent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), "DemPrefAgent"])
