"""The configuration of a learning experiment on one domain condition (Algorithm 3).

:class:`ExperimentConfig` holds every setting that determines the records;
``resolve()`` validates it and fills in the agents, ``to_json``/``from_json``
carry it to worker processes and into run folders.  Names that plugins
register (domains, agents, interaction types, belief samplers, solvers,
acquisitions, teachers) may be given as ``"package.module:Name"`` references:
they travel in the JSON, so a worker imports the same plugin.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import MISSING, asdict, dataclass, field, fields, replace
from typing import Any, Iterator, Mapping

import numpy as np

from inquire_opt._validate import check_memory, estimate_bytes, positive_int
from inquire_opt.core.costs import complete_costs, validate_costs
from inquire_opt.core.domain import Domain, make_domain
from inquire_opt.core.teacher import make_teacher, split_teacher
from inquire_opt.teachers.oracle import oracle_like
from inquire_opt._io import jsonable
from inquire_opt.registry import import_plugins
from inquire_opt.errors import ConfigurationError, InquireError
from inquire_opt.core.interactions import get_interaction
from inquire_opt.learning.agents import agent_spec, agent_types, applicable_agents, asking_options
from inquire_opt.paper import PAPER_COSTS, condition_name

__all__ = [
    "ExperimentConfig",
    "PERFORMANCE_MODES",
    "ESTIMATES",
    "RENAMED_KEYS",
    "upgrade_keys",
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

PERFORMANCE_MODES = ("optimise", "samples")
ESTIMATES = ("mean", "fit")
CAMPAIGN_FORMAT = "inquire-opt campaign v1"
#: version of :meth:`CampaignConfig.fingerprint`'s recipe (1: the resolved JSON of every field).
#: A code default that changes what the records are bumps ``DEFAULTS_VERSION`` instead.
FINGERPRINT_SCHEMA = 2
#: version of the code defaults that decide the records, kept in ``campaign.json``: a campaign is
#: not resumed under other defaults (2: a binary answer judged against T \\ q, not fresh samples)
DEFAULTS_VERSION = 2

#: configuration keys of earlier versions -> today's names (files written then still load)
RENAMED_KEYS = {
    "n_samples": "n_trajectories",
    "tests": "n_test_states",
    "sampler": "belief",
    "sampler_options": "belief_options",
}


def upgrade_keys(d: Mapping[str, Any]) -> dict:
    """``d`` with the keys of earlier versions renamed (:data:`RENAMED_KEYS`)."""
    out = {}
    for key, value in d.items():
        new = RENAMED_KEYS.get(key, key)
        if new in out:
            raise ConfigurationError(f"configuration gives both {key!r} and its new name {new!r}")
        out[new] = value
    return out


@dataclass(frozen=True)
class ExperimentConfig:
    """A learning campaign on one domain condition.  Defaults: the paper's configuration
    (N = 1000, M = 100, K = 20, 10 runs, 1 task, 10 test states, beta = 20)."""

    domain: str = "parameter-estimation"
    agents: tuple[str, ...] | None = None  # None: INQUIRE and every applicable single-type agent
    n_trajectories: int = 1000
    n_weights: int = 100
    n_queries: int = 20
    runs: int = 10
    tasks: int = 1
    n_test_states: int = 10
    beta: float = 20.0
    costs: Mapping[str, float] = field(default_factory=lambda: dict(PAPER_COSTS))
    seed: int = 0
    static_state: bool = False
    belief: str = "restarts"
    belief_options: Mapping[str, Any] = field(default_factory=dict)
    solver: str = "gradient-ascent"
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    domain_options: Mapping[str, Any] = field(default_factory=dict)
    #: "samples" (the paper's metric, the default of run and reproduce alike) or "optimise":
    #: see :mod:`inquire_opt.running.experiment`
    performance: str = "samples"
    acquisition: str = "information-gain"
    agent_options: Mapping[str, Any] = field(default_factory=dict)
    teacher: str = "oracle"
    teacher_options: Mapping[str, Any] = field(default_factory=dict)
    #: the reported estimate: "mean" (the paper's mean(Omega)) or "fit" (the converged
    #: maximum-likelihood fit w_hat); the records hold the distance and performance of both
    estimate: str = "mean"
    #: the interaction types of INQUIRE-like agents (None: every type the domain offers)
    interactions: tuple[str, ...] | None = None
    #: modules imported before anything is built (their import registers plugins)
    plugins: tuple[str, ...] = ()
    asking: Mapping[str, Any] = field(default_factory=dict)  # stopping rules, batches: learning.asking

    def __post_init__(self) -> None:
        # every process that builds this configuration (a worker too) imports the plugins first
        import_plugins(self.plugins)

    def resolve(self) -> "ExperimentConfig":
        """A validated copy with ``agents`` and ``interactions`` filled in; raises
        :class:`ConfigurationError`."""
        domain = self.make_domain()
        positive_int("N (--trajectories)", self.n_trajectories, 2)
        positive_int("M (--weights)", self.n_weights, 1)
        positive_int("K (--queries)", self.n_queries, 1)
        positive_int("runs", self.runs, 1)
        positive_int("tasks", self.tasks, 1)
        positive_int("test states", self.n_test_states, 1)
        positive_int("seed", self.seed, 0)
        if not (isinstance(self.beta, (int, float)) and math.isfinite(self.beta) and self.beta >= 0):
            raise ConfigurationError(f"beta must be finite and >= 0, got {self.beta!r}")
        if self.static_state and not domain.has_state:
            raise ConfigurationError(f"{domain.name} has no state, so it has no static-state condition")
        costs = validate_costs(self.costs)
        if self.estimate not in ESTIMATES:
            raise ConfigurationError(f"estimate must be one of {', '.join(ESTIMATES)}, got {self.estimate!r}")
        if self.performance not in PERFORMANCE_MODES:
            raise ConfigurationError(
                f"performance must be one of {', '.join(PERFORMANCE_MODES)}, got {self.performance!r}"
            )
        from inquire_opt.acquisition.base import ACQUISITIONS

        ACQUISITIONS.get(self.acquisition)  # unknown name: an error with close matches
        interactions = tuple(self.interactions) if self.interactions is not None else domain.interactions
        if not interactions:
            raise ConfigurationError("interactions is empty: an agent needs at least one interaction type")
        agents = tuple(self.agents) if self.agents else tuple(applicable_agents(domain))
        if len(set(agents)) != len(agents):
            raise ConfigurationError(f"an agent is named twice: {agents}")
        for name in agents:
            spec = agent_spec(name)
            types = [get_interaction(t).name for t in agent_types(spec, domain, interactions)]
            missing = [t for t in types if t not in domain.supported_interactions]
            if missing:
                raise ConfigurationError(
                    f"agent {name!r} asks {missing} queries, which {domain.name} does not offer "
                    f"(it offers {list(domain.supported_interactions)})"
                )
            costs = complete_costs(costs, types)  # a type without a given cost: its default_cost
        check_memory(
            estimate_bytes(self.n_trajectories, self.n_weights, self.n_queries, dim=domain.dim, runs=self.runs,
                           tasks=self.tasks, agents=len(agents), held_runs=self.runs * self.tasks),
            what=f"N={self.n_trajectories}, M={self.n_weights}, K={self.n_queries}",
        )
        self.make_belief_sampler()  # unknown sampler, solver or option: fail before any work
        resolved = {"agents": agents, "costs": costs, "beta": float(self.beta), "interactions": interactions,
                    "asking": asking_options(self.asking)}
        if isinstance(self.teacher, str):  # "noisy:beta=2" -> "noisy" and its options
            name, inline = split_teacher(self.teacher)
            resolved.update(teacher=name, teacher_options={**inline, **dict(self.teacher_options)})
        out = ExperimentConfig(**{**asdict(self), **resolved})
        if oracle_like(out.teacher):  # a simulated teacher: bad options fail here, before any work
            out.make_teacher(domain, domain.random_weights(np.random.default_rng(0)))
        return out

    def make_belief_sampler(self, *, trusted: bool = True):
        """The belief sampler, with ``solver`` fitting ``w_hat``.  ``trusted=False`` for a
        configuration read from a folder: solver options that name files or change output
        are then refused."""
        from inquire_opt.learning.beliefs import make_belief_sampler

        options = {"estimate_solver": self.solver, **dict(self.belief_options)}
        if self.solver_options:
            options["estimate_options"] = dict(self.solver_options)
        return make_belief_sampler(self.belief, trusted=trusted, **options)

    def make_teacher(self, domain: Domain, w_star):
        """The teacher of a task (the oracle's own sample set T' has the learner's N unless
        ``teacher_options`` says otherwise)."""
        options = dict(self.teacher_options)
        if oracle_like(self.teacher):  # the oracle and the noisy teachers built on it
            options.setdefault("n_trajectories", self.n_trajectories)
        return make_teacher(self.teacher, domain, w_star, **options)

    def make_domain(self) -> Domain:
        return make_domain(self.domain, **dict(self.domain_options))

    def to_json(self) -> dict:
        d = asdict(self)
        for key in ("agents", "interactions", "plugins"):
            d[key] = list(d[key]) if d[key] is not None else None
        return d

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "ExperimentConfig":
        """The inverse of :meth:`to_json` (unknown keys are an error)."""
        d = upgrade_keys(d)
        known = {f.name for f in fields(cls)}
        extra = sorted(set(d) - known)
        if extra:
            raise ConfigurationError(f"unknown configuration keys {extra}")
        d = dict(d)
        for key in ("agents", "interactions", "plugins"):
            if d.get(key) is not None:
                d[key] = tuple(d[key])
        return cls(**d)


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
    def parse(cls, name: str) -> "Condition":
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
            "domain_options": json.loads(json.dumps({k: dict(v) for k, v in self.domain_options.items()}, default=jsonable)),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "CampaignConfig":
        """The inverse of :meth:`to_json`; a malformed description is a :class:`CampaignError`."""
        if not isinstance(d, Mapping):
            raise CampaignError(f"not an inquire-opt campaign (a JSON {type(d).__name__}, expected an object)")
        if d.get("format") != CAMPAIGN_FORMAT:
            raise CampaignError(f"not an inquire-opt campaign (format {d.get('format')!r}, expected {CAMPAIGN_FORMAT!r})")
        conditions, agents = d.get("conditions"), d.get("agents")
        base, domain_options = d.get("base", {}), d.get("domain_options", {})
        if not isinstance(conditions, list) or not all(
            isinstance(c, Mapping) and isinstance(c.get("domain"), str) and set(c) <= {"domain", "static_state"}
            and isinstance(c.get("static_state", False), bool) for c in conditions
        ):
            raise CampaignError(f"campaign conditions must be a list of {{domain, static_state}}, got {conditions!r}")
        if not isinstance(agents, list) or not all(isinstance(a, str) for a in agents):
            raise CampaignError(f"campaign agents must be a list of names, got {agents!r}")
        if not isinstance(base, Mapping) or not isinstance(domain_options, Mapping) or not all(
            isinstance(v, Mapping) for v in domain_options.values()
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
        text = json.dumps({"schema": FINGERPRINT_SCHEMA, "experiments": experiments}, sort_keys=True,
                          separators=(",", ":"), default=jsonable)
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
