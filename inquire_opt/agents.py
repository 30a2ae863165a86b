"""Agents: INQUIRE over any set of interaction types, and the single-type baselines.

An agent owns Algorithm 1's loop state (the feedback so far and the belief)
and is handed its parts: the domain to sample trajectories from, the
interaction types, optional costs, and a belief sampler.  ``select`` is
Algorithm 2 (every type's best query by expected gain, then the type by Eq. 10);
``learn`` turns the teacher's answer into feedback and updates the belief.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .belief import BeliefSampler, make_belief_sampler
from .costs import validate_costs
from .domain import Domain
from .errors import ConfigurationError, UnknownNameError
from .gain import GainWorkspace, reward_matrix
from .interactions import INTERACTIONS, get_interaction
from .likelihood import FeedbackSet
from .registry import Registry
from .types import Belief, Feedback, Query

__all__ = ["Selection", "InquireAgent", "AgentSpec", "AGENTS", "agent_names", "make_agent"]


@dataclass(frozen=True, eq=False)
class Selection:
    """The chosen query with its expected gain and score (Eq. 10), and the best
    gain each considered type offered."""

    query: Query
    gain: float
    score: float
    gains: dict[str, float] = field(default_factory=dict)


class InquireAgent:
    """INQUIRE (Algorithms 1 and 2) over ``interactions``.

    With ``costs`` the type maximising ``gain / log(cost)`` is asked (Eq. 10;
    costs must exceed 1); without, the plain maximum.  A single-type agent is
    this class with one interaction type.
    """

    def __init__(
        self,
        domain: Domain,
        interactions: Sequence[str],
        *,
        costs: Mapping[str, float] | None = None,
        n_samples: int = 1000,
        n_weights: int = 100,
        beta: float = 20.0,
        sampler: "str | BeliefSampler" = "restarts",
        name: str = "inquire",
        workspace: GainWorkspace | None = None,
    ) -> None:
        if not interactions:
            raise ConfigurationError("an agent needs at least one interaction type")
        types = [get_interaction(i) for i in interactions]
        unsupported = [t.name for t in types if t.name not in domain.interactions]
        if unsupported:
            raise ConfigurationError(
                f"{domain.name} does not offer {unsupported}; it offers {list(domain.interactions)}"
            )
        domain.check_sample_count(n_samples)
        if not isinstance(n_weights, (int, np.integer)) or n_weights < 1:
            raise ConfigurationError(f"the number of weight samples M must be an integer >= 1, got {n_weights!r}")
        if not (math.isfinite(beta) and beta >= 0):
            raise ConfigurationError(f"beta must be finite and >= 0, got {beta}")
        if costs is not None:
            costs = validate_costs(costs)
            missing = [t.name for t in types if t.name not in costs]
            if missing:
                raise ConfigurationError(f"costs given but none for {missing}")
        self.name = name
        self.domain = domain
        self.types = types
        self.costs = costs
        self.n_samples = int(n_samples)
        self.n_weights = int(n_weights)
        self.beta = float(beta)
        self.sampler = make_belief_sampler(sampler)
        self.workspace = workspace or GainWorkspace()
        self.belief: Belief | None = None
        self.feedback: list[Feedback] = []
        self._packed = FeedbackSet.from_sets([], self.beta)

    @property
    def interactions(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.types)

    def reset(self, rng: np.random.Generator) -> Belief:
        """Forget all feedback; the belief becomes M uniform samples."""
        self.feedback = []
        self._packed = FeedbackSet.from_sets([], self.beta)
        self.belief = Belief.uniform(self.domain.dim, self.n_weights, rng)
        return self.belief

    def select(self, state: Any, rng: np.random.Generator) -> Selection:
        """Algorithm 2: sample T from ``state``, then the best (type, query)."""
        if self.belief is None:
            raise ConfigurationError("call reset(rng) before select()")
        samples = self.domain.sample_trajectories(state, self.n_samples, rng)
        r = reward_matrix(samples.phi, self.belief.omega, self.beta)
        best: tuple[float, float, Any, int] | None = None
        gains: dict[str, float] = {}
        for t in self.types:
            g = t.gains(r, self.workspace)
            k = int(np.argmax(g))
            gains[t.name] = float(g[k])
            score = g[k] / math.log(self.costs[t.name]) if self.costs is not None else g[k]
            if best is None or score > best[0]:
                best = (float(score), float(g[k]), t, k)
        score, gain, t, k = best  # type: ignore[misc]
        return Selection(query=t.make_query(k, samples), gain=gain, score=score, gains=gains)

    def learn(self, query: Query, answer: Any, rng: np.random.Generator) -> Belief:
        """Add the teacher's ``answer`` to the feedback and update the belief."""
        if self.belief is None:
            raise ConfigurationError("call reset(rng) before learn()")
        interaction = get_interaction(query.interaction)
        feedback = interaction.make_feedback(
            query, answer, lambda: self.domain.sample_trajectories(query.state, self.n_samples, rng)
        )
        self.feedback.append(feedback)
        self._packed = self._packed.extend(FeedbackSet.from_feedback([feedback], self.beta))
        self.belief = self.sampler.update(self._packed, self.belief, rng)
        return self.belief


@dataclass(frozen=True)
class AgentSpec:
    """How to build a named agent: its types (``None``: all the domain offers)
    and whether it weighs gains by cost."""

    name: str
    interactions: tuple[str, ...] | None
    weighted: bool = False
    description: str = ""


AGENTS: Registry[AgentSpec] = Registry("agent")
AGENTS.register("inquire", AgentSpec("inquire", None, False, "INQUIRE over every type the domain offers, unweighted"))
AGENTS.register(
    "inquire-weighted",
    AgentSpec("inquire-weighted", None, True, "INQUIRE over every type the domain offers, gains weighted by cost"),
)


def _single_type_specs() -> dict[str, AgentSpec]:
    return {
        t.agent_name: AgentSpec(t.agent_name, (t.name,), False, f"{t.name} queries only")
        for t in (INTERACTIONS.get(n) for n in INTERACTIONS)
    }


def agent_names() -> list[str]:
    """Every agent name: the INQUIRE variants and one single-type agent per interaction type."""
    return list(AGENTS) + list(_single_type_specs())


def agent_spec(name: str) -> AgentSpec:
    if name in AGENTS:
        return AGENTS.get(name)
    singles = _single_type_specs()
    if name in singles:
        return singles[name]
    probe = Registry("agent")
    for n in agent_names():
        probe.register(n, n)
    raise UnknownNameError(probe.unknown_message(name))


def applicable_agents(domain: Domain) -> list[str]:
    """The agents that can run on ``domain``: INQUIRE and the single-type agents of its types."""
    singles = [s.name for s in _single_type_specs().values() if s.interactions[0] in domain.interactions]
    return ["inquire"] + singles


def make_agent(name: str, domain: Domain, *, costs: Mapping[str, float] | None = None, **kwargs: Any) -> InquireAgent:
    """Build the agent called ``name`` for ``domain``; ``costs`` feed a weighted agent."""
    spec = agent_spec(name)
    types = spec.interactions if spec.interactions is not None else domain.interactions
    if spec.weighted and costs is None:
        raise ConfigurationError(f"agent {name!r} weighs by cost: give costs")
    return InquireAgent(domain, types, costs=costs if spec.weighted else None, name=name, **kwargs)
