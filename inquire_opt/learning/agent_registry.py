"""The named agents: :class:`AgentSpec` (how to build one), the ``AGENTS`` registry (the
INQUIRE variants, DemPref, and a single-type agent per interaction type, plus plugins by the
``inquire_opt.agents`` entry-point group), and the lookups :func:`agent_spec`,
:func:`agent_names`, :func:`applicable_agents`, :func:`agent_types`.  :func:`make_agent`
(:mod:`inquire_opt.learning.agents`) builds an agent from its spec."""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from inquire_opt.core.domain import Domain
from inquire_opt.core.interactions import INTERACTIONS
from inquire_opt.errors import ConfigurationError, UnknownNameError
from inquire_opt.registry import Registry

if TYPE_CHECKING:
    from inquire_opt.learning.agents import InquireAgent

__all__ = ["AgentSpec", "AGENTS", "DEMPREF_TYPES", "agent_names", "agent_spec", "applicable_agents", "agent_types"]


@dataclass(frozen=True)
class AgentSpec:
    """How to build a named agent: its types (``None``: all the domain offers),
    whether it weighs gains by cost, its acquisition function (``None``: the
    caller's choice, information gain by default), and, for agents that are not
    a plain :class:`InquireAgent`, a ``factory`` called with :class:`InquireAgent`'s keywords
    (``factory(domain, interactions=..., costs=..., name=..., sizes=..., ...)``; without
    ``interactions`` when the spec fixes them) and its own; ``options``: its options by name,
    flat as a configuration's ``agent_options`` gives them: a field of an option object
    (``betas="estimate"``, :mod:`~inquire_opt.learning.agent_options`) is set in that object,
    a factory's own option (``states=4``) is the default of that keyword;
    ``stream``: the agent whose random streams it shares in an experiment (paired with it;
    default its own name)."""

    name: str
    interactions: tuple[str, ...] | None
    weighted: bool = False
    description: str = ""
    acquisition: str | None = None
    factory: Callable[..., InquireAgent] | None = None
    options: Mapping[str, Any] = field(default_factory=dict)
    stream: str | None = None


def _as_agent_spec(obj: Any, reference: str) -> AgentSpec:
    """What an agent reference names: an :class:`AgentSpec`, or an agent class (or any
    callable taking :class:`InquireAgent`'s arguments) over the types the domain offers."""
    if isinstance(obj, AgentSpec):
        return obj
    if callable(obj):
        return AgentSpec(reference, None, False, getattr(obj, "__doc__", "") or "", factory=obj)
    raise ConfigurationError(
        f"agent reference {reference!r} names {obj!r}, which is neither an AgentSpec nor an agent class"
    )


AGENTS: Registry[AgentSpec] = Registry("agent", group="inquire_opt.agents", coerce=_as_agent_spec)
AGENTS.register("inquire", AgentSpec("inquire", None, False, "INQUIRE over every type the domain offers, unweighted"))
AGENTS.register(
    "inquire-weighted",
    AgentSpec("inquire-weighted", None, True, "INQUIRE over every type the domain offers, gains weighted by cost"),
)
AGENTS.register(
    "inquire-betas",
    AgentSpec(
        "inquire-betas",
        None,
        False,
        "INQUIRE with a beta per interaction type, estimated",
        options={"betas": "estimate"},
        stream="inquire",
    ),
)
for _name in ("inquire-s4", "inquire-s16", "inquire-weighted-s4", "inquire-weighted-s16"):  # choosing the state too
    AGENTS.register(_name, "inquire_opt.learning.states:" + _name.upper().replace("-", "_"))
for _name in ("inquire-answers", "inquire-weighted-answers"):  # weighing gains by the chance of an answer
    AGENTS.register(_name, "inquire_opt.learning.answers:" + _name.upper().replace("-", "_"))
#: DemPref (Palan et al. 2019) is defined by its two types: demonstrations first, then preferences
DEMPREF_TYPES = ("demonstration", "preference")
AGENTS.register("dempref", "inquire_opt.learning.dempref:DEMPREF")


def _single_type_specs() -> dict[str, AgentSpec]:
    return {
        t.agent_name: AgentSpec(t.agent_name, (t.name,), False, f"{t.name} queries only")
        for t in (INTERACTIONS.get(n) for n in INTERACTIONS)
    }


def agent_names() -> list[str]:
    """Every agent name: the INQUIRE variants, DemPref and one single-type agent per interaction type."""
    return list(AGENTS) + list(_single_type_specs())


def agent_spec(name: str) -> AgentSpec:
    """The spec of a registered agent, a single-type agent, or a ``"module:Name"`` reference."""
    singles = _single_type_specs()
    if isinstance(name, str) and name in singles and name not in AGENTS:
        return singles[name]
    try:
        return AGENTS.get(name)
    except UnknownNameError:
        known = agent_names()
        close = difflib.get_close_matches(str(name), known, n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise UnknownNameError(
            f"unknown agent {name!r}.{hint} Known: {', '.join(sorted(known))} (or give a plugin as 'package.module:Name')."
        ) from None


def applicable_agents(domain: Domain) -> list[str]:
    """The default agents for ``domain``: INQUIRE and the single-type agents of its types
    (DemPref and the weighted INQUIRE are chosen by name)."""
    singles = [
        s.name for s in _single_type_specs().values() if s.interactions and s.interactions[0] in domain.interactions
    ]
    return ["inquire"] + singles


def agent_types(spec: AgentSpec, domain: Domain, interactions: Sequence[str] | None = None) -> tuple[str, ...]:
    """The interaction types an agent asks: its spec's own, or (for INQUIRE-like agents
    whose spec leaves them open) ``interactions`` when given, else every type ``domain`` offers."""
    if spec.interactions is not None:
        return tuple(spec.interactions)
    return tuple(interactions) if interactions is not None else domain.interactions
