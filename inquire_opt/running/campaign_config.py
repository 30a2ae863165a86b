"""The configuration of a campaign: conditions x agents x tasks x runs with shared settings
(:class:`CampaignConfig`), its units, and the fingerprint of what determines its records.

(:mod:`inquire_opt.running.config` re-exports it with :class:`ExperimentConfig`.)
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator, Mapping
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from typing import Any

from inquire_opt._io import jsonable
from inquire_opt.core.interactions import get_interaction
from inquire_opt.errors import ConfigurationError, InquireError
from inquire_opt.learning.agents import agent_spec, agent_types
from inquire_opt.paper import condition_name
from inquire_opt.registry import import_plugins
from inquire_opt.running.experiment_config import ExperimentConfig, upgrade_keys

__all__ = [
    "Condition",
    "CampaignConfig",
    "CampaignUnit",
    "CampaignError",
    "agent_applies",
    "iter_campaign_units",
    "CAMPAIGN_FORMAT",
    "FINGERPRINT_SCHEMA",
    "DEFAULTS_VERSION",
]

CAMPAIGN_FORMAT = "inquire-opt campaign v1"
#: version of :meth:`CampaignConfig.fingerprint`'s recipe (1: the resolved JSON of every field).
#: A code default that changes what the records are bumps ``DEFAULTS_VERSION`` instead.
FINGERPRINT_SCHEMA = 2
#: version of the code defaults that decide the records, kept in ``campaign.json``: a campaign is
#: not resumed under other defaults (2: a binary answer judged against T \\ q, not fresh samples)
DEFAULTS_VERSION = 2


# --------------------------------------------------------------------------- campaigns
class CampaignError(InquireError):
    """A run folder that cannot be resumed as asked (another campaign, damaged files)."""


@dataclass(frozen=True)
class Condition:
    """A domain in its static- or changing-state condition (domains without a state have one)."""

    domain: str
    static_state: bool = False

    @property
    def name(self) -> str:
        return condition_name(self.domain, self.static_state)

    @classmethod
    def parse(cls, name: str) -> Condition:
        """``lds_static`` / ``lander_changing`` / ``parameter_estimation`` -> Condition."""
        text = name.strip().replace("_", "-")
        for suffix, static in (("-static", True), ("-changing", False)):
            if text.endswith(suffix):
                return cls(text[: -len(suffix)], static)
        return cls(text, False)


def agent_applies(agent: str, domain, interactions=None) -> bool:
    """Whether ``agent`` can run on ``domain`` (every type it asks is offered, and a state to choose
    for an agent that chooses its query state); ``interactions``
    are the types of INQUIRE-like agents (None: every type the domain offers)."""
    spec = agent_spec(agent)
    if getattr(spec.factory, "needs_state", False) and not domain.has_state:
        return False  # it chooses among query states: none to choose on parameter estimation
    types = agent_types(spec, domain, interactions)
    return all(get_interaction(t).name in domain.supported_interactions for t in types)


@dataclass(frozen=True)
class CampaignUnit:
    condition: str
    agent: str
    task: int
    run: int

    @property
    def key(self) -> str:
        return f"{self.condition}/{self.agent}/t{self.task}/r{self.run}"

    @property
    def relpath(self) -> str:
        return f"units/{self.condition}/{self.agent}-t{self.task}-r{self.run}.json"


@dataclass(frozen=True)
class CampaignConfig:
    """Conditions x agents x tasks x runs with shared settings (``base``: every
    :class:`ExperimentConfig` field but domain, static state and agents).
    An agent that does not apply to a condition's domain (demonstrations in
    parameter estimation) is left out of that condition."""

    conditions: tuple[Condition, ...]
    agents: tuple[str, ...]
    base: Mapping[str, Any] = field(default_factory=dict)
    name: str = "campaign"
    #: domain name -> options for that domain's constructor (e.g. a smaller lander optimiser)
    domain_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def experiments(self) -> dict[str, ExperimentConfig]:
        """Condition name -> resolved configuration (raises :class:`ConfigurationError`)."""
        if not self.conditions:
            raise ConfigurationError("a campaign needs at least one condition")
        if not self.agents:
            raise ConfigurationError("a campaign needs at least one agent")
        if isinstance(self.conditions, (str, Condition)) or not all(isinstance(c, Condition) for c in self.conditions):
            raise ConfigurationError(
                f"a campaign's conditions are a tuple of Condition (Condition('pizza', "
                f"static_state=True), or Condition.parse('pizza_static')), got {self.conditions!r:.80}"
            )
        if isinstance(self.agents, str) or not all(isinstance(a, str) for a in self.agents):
            raise ConfigurationError(f"a campaign's agents are a tuple of agent names, got {self.agents!r:.80}")
        if not isinstance(self.base, Mapping) or not isinstance(self.domain_options, Mapping):
            raise ConfigurationError("a campaign's base and domain_options are mappings (settings by name)")
        import_plugins(self.base.get("plugins", ()))
        for interaction in self.base.get("interactions") or ():
            get_interaction(interaction)  # a plugin type by reference names its single-type agent
        for agent in self.agents:
            agent_spec(agent)  # unknown names fail here, with close matches
        reserved = {"domain", "static_state", "agents", "domain_options"} & set(self.base)
        if reserved:
            raise ConfigurationError(f"campaign settings may not set {sorted(reserved)}: they come from the conditions")
        out: dict[str, ExperimentConfig] = {}
        for cond in self.conditions:
            if cond.name in out:
                raise ConfigurationError(f"condition {cond.name!r} is named twice")
            probe = ExperimentConfig(
                domain=cond.domain,
                static_state=cond.static_state,
                domain_options=dict(self.domain_options.get(cond.domain, {})),
                **dict(self.base),
            )
            domain = probe.make_domain()
            agents = tuple(a for a in self.agents if agent_applies(a, domain, probe.interactions))
            if not agents:
                raise ConfigurationError(f"none of the agents {list(self.agents)} applies to {cond.name}")
            out[cond.name] = replace(probe, agents=agents).resolve()
        return out

    def to_json(self) -> dict:
        return {
            "format": CAMPAIGN_FORMAT,
            "name": self.name,
            "conditions": [asdict(c) for c in self.conditions],
            "agents": list(self.agents),
            "base": json.loads(json.dumps(dict(self.base), default=jsonable)),
            "domain_options": json.loads(
                json.dumps({k: dict(v) for k, v in self.domain_options.items()}, default=jsonable)
            ),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> CampaignConfig:
        """The inverse of :meth:`to_json`; a malformed description is a :class:`CampaignError`."""
        if not isinstance(d, Mapping):
            raise CampaignError(f"not an inquire-opt campaign (a JSON {type(d).__name__}, expected an object)")
        if d.get("format") != CAMPAIGN_FORMAT:
            raise CampaignError(
                f"not an inquire-opt campaign (format {d.get('format')!r}, expected {CAMPAIGN_FORMAT!r})"
            )
        conditions, agents = d.get("conditions"), d.get("agents")
        base, domain_options = d.get("base", {}), d.get("domain_options", {})
        if not isinstance(conditions, list) or not all(
            isinstance(c, Mapping)
            and isinstance(c.get("domain"), str)
            and set(c) <= {"domain", "static_state"}
            and isinstance(c.get("static_state", False), bool)
            for c in conditions
        ):
            raise CampaignError(f"campaign conditions must be a list of {{domain, static_state}}, got {conditions!r}")
        if not isinstance(agents, list) or not all(isinstance(a, str) for a in agents):
            raise CampaignError(f"campaign agents must be a list of names, got {agents!r}")
        if (
            not isinstance(base, Mapping)
            or not isinstance(domain_options, Mapping)
            or not all(isinstance(v, Mapping) for v in domain_options.values())
        ):
            raise CampaignError("campaign base and domain_options must be JSON objects")
        base = upgrade_keys(base)
        unknown = sorted(set(base) - {f.name for f in fields(ExperimentConfig)})
        if unknown:
            raise CampaignError(f"unknown campaign settings {unknown}")
        return cls(
            conditions=tuple(Condition(c["domain"], c.get("static_state", False)) for c in conditions),
            agents=tuple(agents),
            base=base,
            name=str(d.get("name", "campaign")),
            domain_options=dict(domain_options),
        )

    def fingerprint(self) -> str:
        """A hash of what determines the records: per condition, the resolved value of
        every :class:`ExperimentConfig` field that differs from its default, with
        :data:`FINGERPRINT_SCHEMA`; a new field whose default keeps the old behaviour
        leaves the fingerprints of existing campaigns as they were."""
        defaults = {f.name: _canonical(_field_default(f)) for f in fields(ExperimentConfig)}
        defaults.update(_FINGERPRINT_DEFAULTS)  # defaults that changed: hashed as before
        experiments = {}
        for name, cfg in self.experiments().items():
            values = _canonical(cfg.to_json())
            experiments[name] = {k: v for k, v in values.items() if k not in defaults or v != defaults[k]}
        text = json.dumps(
            {"schema": FINGERPRINT_SCHEMA, "experiments": experiments},
            sort_keys=True,
            separators=(",", ":"),
            default=jsonable,
        )
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


#: defaults the fingerprint keeps as they were when a default changed, so the fingerprints
#: of existing campaigns stay valid (performance was "optimise" before it became "samples")
_FINGERPRINT_DEFAULTS = {"performance": "optimise"}


def _field_default(f) -> Any:
    if f.default_factory is not MISSING:  # type: ignore[misc]
        return f.default_factory()
    return None if f.default is MISSING else f.default


def _canonical(value: Any) -> Any:
    """``value`` as plain JSON data (tuples as lists, arrays as lists)."""
    return json.loads(json.dumps(value, sort_keys=True, default=jsonable))


def iter_campaign_units(experiments: Mapping[str, ExperimentConfig]) -> Iterator[CampaignUnit]:
    """Every unit, in the campaign's fixed order (condition, task, run, agent)."""
    for cond, cfg in experiments.items():
        for task in range(cfg.tasks):
            for run in range(cfg.runs):
                for agent in cfg.agents or ():
                    yield CampaignUnit(cond, agent, task, run)
