"""Campaign presets: the paper's evaluation and a minutes-long version of the same shape."""

from __future__ import annotations

from typing import Any

from inquire_opt import paper as _paper
from inquire_opt.paper import PAPER_AGENTS
from inquire_opt.running.config import CampaignConfig, Condition

__all__ = [
    "PAPER_CONDITIONS",
    "STATE_STUDY_AGENTS",
    "STATE_STUDY_CONDITIONS",
    "paper_campaign",
    "fast_campaign",
    "state_selection_campaign",
    "with_optimal_demonstrations",
]

PAPER_CONDITIONS = tuple(Condition(domain, static) for domain, static in _paper.PAPER_CONDITIONS)


def paper_campaign(**overrides: Any) -> CampaignConfig:
    """The paper's evaluation (Section 4, Figs. 1-4): every domain condition, INQUIRE
    unweighted and cost-weighted (20/15/10/5), DemPref (3 demonstrations) and the
    four single-type agents; N = 1000, M = 100, K = 20, 10 runs, 10 test states,
    beta = 20.  Performance is the reference implementation's metric over a fixed
    sample set per test state (``performance="samples"``), which is what Fig. 4
    reports; ``overrides`` replace any shared setting."""
    base = {
        **_paper.PAPER_CONFIG,
        "seed": 0,
        "performance": "samples",
        "agent_options": {"dempref": {"n_demonstrations": 3}},
    }
    base.update(overrides)
    return CampaignConfig(PAPER_CONDITIONS, PAPER_AGENTS, base, name="paper")


def fast_campaign(**overrides: Any) -> CampaignConfig:
    """The paper campaign's shape (every condition and agent) at a size that runs in
    minutes: N = 40, M = 20, K = 6, 2 runs, 2 test states, and a smaller lander optimiser."""
    base = {
        "n_trajectories": 40,
        "n_weights": 20,
        "n_queries": 6,
        "runs": 2,
        "tasks": 1,
        "n_test_states": 2,
        "beta": 20.0,
        "seed": 0,
        "performance": "samples",
        "agent_options": {"dempref": {"n_demonstrations": 3}},
    }
    base.update(overrides)
    domain_options = {"lander": {"pool_size": 40, "cem_iterations": 1, "cem_population": 8}, "lds": {"n_starts": 1}}
    return CampaignConfig(PAPER_CONDITIONS, PAPER_AGENTS, base, name="paper-fast", domain_options=domain_options)


def with_optimal_demonstrations(config: CampaignConfig) -> CampaignConfig:
    """``config`` with the oracle demonstrating the domain optimiser's trajectory (instead of the
    paper's best of its own sample set) and every agent comparing a demonstration with the
    query's samples and the demonstration's own neighbourhood (``demonstration_contrast="both"``),
    the learner option for near-optimal demonstrations."""
    base = dict(config.base)
    agent_options = {a: dict(o) for a, o in dict(base.get("agent_options", {})).items()}
    for agent in config.agents:
        agent_options.setdefault(agent, {})["demonstration_contrast"] = "both"
    base["agent_options"] = agent_options
    base["teacher_options"] = {**dict(base.get("teacher_options", {})), "demonstration": "optimal"}
    return CampaignConfig(
        config.conditions, config.agents, base, name=f"{config.name}-optimal", domain_options=config.domain_options
    )


#: the state-selection study (issue: choosing the query state too): INQUIRE with S = 1, 4, 16
#: candidate states, unweighted and cost-weighted, beside the single-type agents
STATE_STUDY_AGENTS = (
    "inquire",
    "inquire-s4",
    "inquire-s16",
    "inquire-weighted",
    "inquire-weighted-s4",
    "inquire-weighted-s16",
    "demo-only",
    "preferences-only",
    "corrections-only",
    "binary-only",
)
STATE_STUDY_CONDITIONS = (Condition("lds", False), Condition("lander", False), Condition("pizza", False))


def state_selection_campaign(*, fast: bool = False, **overrides: Any) -> CampaignConfig:
    """The state-selection study: the paper's configuration (``fast``: the fast preset's
    size) on the linear system, Lunar Lander and pizza in the changing-state condition, with
    :data:`STATE_STUDY_AGENTS`.  The agents that do not choose are asked from the first
    candidate, the run's own query state, so their records are the paper campaign's."""
    config = (fast_campaign if fast else paper_campaign)(**overrides)
    return CampaignConfig(
        STATE_STUDY_CONDITIONS,
        STATE_STUDY_AGENTS,
        config.base,
        name=f"states{'-fast' if fast else ''}",
        domain_options=config.domain_options,
    )
