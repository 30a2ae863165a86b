"""The configuration of a learning experiment on one domain condition (Algorithm 3).

(:mod:`inquire_opt.running.config` re-exports it with the campaigns' configuration.)

:class:`ExperimentConfig` holds every setting that determines the records;
``resolve()`` validates it and fills in the agents, ``to_json``/``from_json``
carry it to worker processes and into run folders.  Names that plugins
register (domains, agents, interaction types, belief samplers, solvers,
acquisitions, teachers) may be given as ``"package.module:Name"`` references:
they travel in the JSON, so a worker imports the same plugin.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from inquire_opt._validate import check_memory, estimate_bytes, positive_int
from inquire_opt.core.costs import complete_costs, validate_costs
from inquire_opt.core.domain import Domain, make_domain
from inquire_opt.core.interactions import get_interaction
from inquire_opt.core.options import check_options, defaults_schema, options_schema
from inquire_opt.core.teacher import TEACHERS, make_teacher, split_teacher
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import agent_spec, agent_types, applicable_agents, asking_options
from inquire_opt.paper import PAPER_COSTS
from inquire_opt.registry import import_plugins
from inquire_opt.running.config_checks import check_fields, lenient, merge_teacher_options
from inquire_opt.running.guard import guard_domain
from inquire_opt.teachers.oracle import oracle_like

__all__ = ["ExperimentConfig", "PERFORMANCE_MODES", "ESTIMATES", "RENAMED_KEYS", "upgrade_keys"]

PERFORMANCE_MODES = ("optimise", "samples")
ESTIMATES = ("mean", "fit")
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
        if isinstance(self.plugins, str) or not all(isinstance(m, str) for m in self.plugins):
            raise ConfigurationError(
                f"ExperimentConfig option plugins must be a list of module names, got {self.plugins!r:.60}"
            )
        import_plugins(self.plugins)

    def resolve(self) -> ExperimentConfig:
        """A validated copy with ``agents`` and ``interactions`` filled in; raises
        :class:`ConfigurationError`."""
        check_fields(self)  # every value of the kind its field says, before any plugin is built
        domain = guard_domain(self.make_domain(), self.domain)  # a plugin that misbehaves is named
        self._check_values(domain)
        costs = validate_costs(self.costs)
        self._check_modes()
        interactions = tuple(self.interactions) if self.interactions is not None else domain.interactions
        if not interactions:
            raise ConfigurationError("interactions is empty: an agent needs at least one interaction type")
        agents, costs = self._agents_and_costs(domain, interactions, costs)
        self._check_memory(domain, len(agents))
        self._check_plugin_options()
        resolved = {
            "agents": agents,
            "costs": costs,
            "beta": float(self.beta),
            "interactions": interactions,
            "asking": asking_options(self.asking),
        }
        if isinstance(self.teacher, str):  # "noisy:beta=2" -> "noisy" and its options
            name, inline = split_teacher(self.teacher)
            resolved.update(teacher=name, teacher_options=merge_teacher_options(name, inline, self.teacher_options))
        out = ExperimentConfig(**{**asdict(self), **resolved})
        out._check_teacher(domain)
        return out

    def _check_values(self, domain) -> None:
        """The sizes and the seed, and a static-state condition only for a domain with a state."""
        positive_int("N (--trajectories)", self.n_trajectories, 2)
        positive_int("M (--weights)", self.n_weights, 1)
        positive_int("K (--queries)", self.n_queries, 1)
        positive_int("runs", self.runs, 1)
        positive_int("tasks", self.tasks, 1)
        positive_int("test states", self.n_test_states, 1)
        positive_int("seed", self.seed, 0)
        if self.static_state and not domain.has_state:
            raise ConfigurationError(f"{domain.name} has no state, so it has no static-state condition")

    def _check_modes(self) -> None:
        """The estimate, the performance metric and the acquisition are known."""
        if self.estimate not in ESTIMATES:
            raise ConfigurationError(f"estimate must be one of {', '.join(ESTIMATES)}, got {self.estimate!r}")
        if self.performance not in PERFORMANCE_MODES:
            raise ConfigurationError(
                f"performance must be one of {', '.join(PERFORMANCE_MODES)}, got {self.performance!r}"
            )
        from inquire_opt.acquisition.base import ACQUISITIONS

        ACQUISITIONS.get(self.acquisition)  # unknown name: an error with close matches

    def _agents_and_costs(self, domain, interactions: tuple, costs) -> tuple[tuple, Any]:
        """The agents (default: every one the domain can run), each asking only types the domain
        offers, and the costs completed with the default cost of every type they ask."""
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
        return agents, costs

    def _check_memory(self, domain, n_agents: int) -> None:
        check_memory(
            estimate_bytes(
                self.n_trajectories,
                self.n_weights,
                self.n_queries,
                dim=domain.dim,
                runs=self.runs,
                tasks=self.tasks,
                agents=n_agents,
                held_runs=self.runs * self.tasks,
                test_states=self.tasks * self.n_test_states,
            ),
            what=f"N={self.n_trajectories}, M={self.n_weights}, K={self.n_queries}, {self.runs} run(s), "
            f"{self.tasks} task(s), {self.n_test_states} test state(s)",
        )

    def _check_plugin_options(self) -> None:
        """The belief sampler's and solver's options, then the sampler built: unknown sampler, solver
        or option fail before any work."""
        from inquire_opt.learning.beliefs import BELIEFS
        from inquire_opt.learning.weight_solvers import SOLVERS

        for kind, registry, name, options in (
            ("belief sampler", BELIEFS, self.belief, self.belief_options),
            ("solver", SOLVERS, self.solver, self.solver_options),
        ):
            if isinstance(name, str):  # wrong kinds of value named before the plugin's own checks
                check_options(f"{kind} {name!r}", lenient(defaults_schema(registry.get(name).options)), options)
        self.make_belief_sampler()

    def _check_teacher(self, domain) -> None:
        """A resolved configuration's teacher options (a person's teacher too), and a simulated
        teacher built once: bad options fail here, before any work."""
        if isinstance(self.teacher, (str, type)):
            cls = TEACHERS.get(self.teacher) if isinstance(self.teacher, str) else self.teacher
            check_options(
                f"teacher {getattr(cls, 'name', self.teacher)!r}",
                options_schema(cls, skip=("domain", "w_star")),
                self.teacher_options,
            )
        if oracle_like(self.teacher):
            self.make_teacher(domain, domain.random_weights(np.random.default_rng(0)))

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
    def from_json(cls, d: Mapping[str, Any]) -> ExperimentConfig:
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
