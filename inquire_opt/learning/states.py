"""Choosing the query state too: the paper's stated future work (Section 6), for every type.

The paper's INQUIRE is handed the state it queries from.  :class:`StateSelectingAgent`
is offered ``S`` candidate states at each query, each with its own sample set T (drawn
by the experiment, shared with every agent offered the same state), and chooses the
state, the interaction type and the query together by the paper's criterion (Eq. 10):

    (s, type, q) = argmax over s, types, q in Q_type(s) of  IG(q) / log(cost(type))

(the plain gain without costs).  It is Algorithm 2 run from every candidate and the best
kept, which is exact: Algorithm 2 already maximises over the types and queries of one
state, so the maximum of the per-state maxima is the joint maximum.  Ties go to the
earliest candidate, so ``S`` copies of one state choose as one state does.  The gain is
deterministic and reuses the agent's kernel workspace across the candidates, so the
agent's random streams are those of the agent without state selection: with ``S = 1``
its records are INQUIRE's, bit for bit.

Cost: ``S`` times one selection (the reward matrix and every type's gain per candidate),
plus the candidates' sample sets (``S - 1`` extra sets of N trajectories per query);
``benchmarks/bench_states.py`` measures both.

The registered agents: ``inquire-s4``, ``inquire-s16`` and their cost-weighted twins
``inquire-weighted-s4``, ``inquire-weighted-s16``; any ``S`` with the agent option
``states`` (``agent_options={"inquire-s4": {"states": 8}}``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.domain import Domain
from inquire_opt.core.types import TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import AgentSpec, InquireAgent, Selection

__all__ = ["StateSelectingAgent", "choose_state"]


def choose_state(
    agent: InquireAgent, candidates: Sequence[tuple[Any, TrajectorySet]], rng: np.random.Generator
) -> tuple[int, Selection]:
    """The candidate (index into ``candidates``: ``(state, samples)`` pairs) whose best query
    scores highest by Eq. 10, and that query; ties go to the earlier candidate."""
    if not candidates:
        raise ConfigurationError("choose a state among at least one candidate")
    best: tuple[int, Selection] | None = None
    for index, (state, samples) in enumerate(candidates):
        selection = agent.select(state, rng, samples=samples)
        if best is None or selection.score > best[1].score:
            best = (index, selection)
    return best  # type: ignore[return-value]


class StateSelectingAgent(InquireAgent):
    """INQUIRE that also chooses the query state among ``states`` candidates (see the module
    docstring).  ``select`` (one state) is INQUIRE's; :meth:`select_state` chooses among several."""

    #: a campaign leaves it out of domains without a query state (parameter estimation)
    needs_state = True

    def __init__(self, domain: Domain, interactions: Sequence[str], *, states: int = 4, **options: Any) -> None:
        self.n_states = positive_int("states", states, 1)
        if self.n_states > 1 and not domain.has_state:
            raise ConfigurationError(f"{domain.name} has no query state to choose: use states=1 or plain INQUIRE")
        super().__init__(domain, interactions, **options)

    def select_state(
        self, candidates: Sequence[tuple[Any, TrajectorySet]], rng: np.random.Generator
    ) -> tuple[int, Selection]:
        """Choose among the first ``n_states`` of ``candidates``; returns (index, selection)."""
        if len(candidates) < self.n_states:
            raise ConfigurationError(f"{self.name} chooses among {self.n_states} states, offered {len(candidates)}")
        return choose_state(self, candidates[: self.n_states], rng)


def _spec(states: int, weighted: bool) -> AgentSpec:
    base = "inquire-weighted" if weighted else "inquire"
    how = "gains weighted by cost" if weighted else "unweighted"
    return AgentSpec(
        f"{base}-s{states}",
        None,
        weighted,
        f"INQUIRE choosing the query state among {states} candidates as well, {how}",
        factory=StateSelectingAgent,
        options={"states": states},
        stream=base,
    )


#: the registered state-selecting agents (``learning.agent_registry`` registers them by these names)
INQUIRE_S4, INQUIRE_S16 = _spec(4, False), _spec(16, False)
INQUIRE_WEIGHTED_S4, INQUIRE_WEIGHTED_S16 = _spec(4, True), _spec(16, True)
