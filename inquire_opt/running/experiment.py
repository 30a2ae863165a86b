"""Algorithm 3: learning runs over tasks, agents and runs, with per-query records.

Seeding: every random draw comes from generators derived from one root seed
by ``numpy.random.SeedSequence(seed, spawn_key=...)`` keys that name what they
are for, so the records do not depend on the order units run in:

- ``(0, task)``: the ground truth ``w*`` and the X test states of a task;
- ``(1, task, run)``: the K query states of a run (one state repeated K times
  in the static-state condition);
- ``(2, task, run, crc32(agent))``: the agent's own draws (belief, the binary
  update's fresh samples), the teacher's and the evaluation's, as three
  spawned children;
- ``(3, task, run, k)``: the N trajectories sampled from query state k of a run,
  shared by every agent (common random numbers: agents are compared on the
  same sample sets, and a campaign samples each set once, not once per agent);
- ``(4, task, x)``: the N trajectories of test state x (``performance="samples"``);
- ``(7, task, run, k)``: the extra candidate query states of query k, for an agent that
  chooses its query state among S (:mod:`inquire_opt.learning.states`; the first
  candidate is the run's query state k, so the other agents are asked from it), and
  ``(8, task, run, k, j)``: the N trajectories of candidate j >= 1;
- ``(6, task, run, k, purpose, round)``: the oracle's own uniform sample sets T' at
  query k of a run (demonstration, binary threshold, each rejection-sampling round
  of a correction), shared by every agent's oracle in the run (common random
  numbers, :class:`~inquire_opt.teachers.oracle.CommonSamples`).

Every agent thus sees the same tasks, test states, ground truths, query
states and sample sets, and adding an agent changes no other agent's records.

A unit's inputs that do not depend on the agent are computed by
:func:`prepare_task` and :func:`prepare_run`; they are pure functions of the
configuration, so a campaign can compute them once and hand them to its
workers (:mod:`inquire_opt.running.campaign`) without changing any record.

Performance (``performance``): ``"optimise"`` scores the domain's optimised
trajectory under ``w_hat`` against the optimised best and worst under ``w*``;
``"samples"`` is the reference implementation's metric: within a fixed set of
N sampled trajectories per test state, the best one under ``w_hat`` scored
between the set's worst and best under ``w*`` (no optimiser per query, so a
campaign can afford it every query; it stays in [0, 1]).
"""

from __future__ import annotations

from collections import Counter

import json
import math
import time
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Belief
from inquire_opt.core.metrics import distance, performance
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import agent_spec, make_agent
from inquire_opt.running.config import PERFORMANCE_MODES, ExperimentConfig
from inquire_opt.running.records import RECORD_FIELDS, OnQuery, QueryRecord, query_columns
from inquire_opt.running.seeds import agent_key, rng_for
from inquire_opt.teachers.oracle import CommonSamples
from inquire_opt.core.costs import cost_of

__all__ = [
    "ExperimentConfig",
    "Unit",
    "TaskData",
    "prepare_task",
    "prepare_run",
    "query_states",
    "candidate_states",
    "run_unit",
    "iter_units",
    "run_experiment",
    "RECORD_FIELDS",
    "PERFORMANCE_MODES",
    "QueryRecord",
]


@dataclass(frozen=True)
class Unit:
    """One learning run: an agent on a task's run."""

    agent: str
    task: int
    run: int


@dataclass(frozen=True, eq=False)
class TaskData:
    """What every unit of a task shares: ``w*``, the X test states, and the rewards
    under ``w*`` that scale performance (``test_phi``: the test states' sample
    sets, for ``performance="samples"``)."""

    task: int
    w_star: np.ndarray
    test_states: list
    reward_max: np.ndarray
    reward_min: np.ndarray
    test_phi: list | None = None


def prepare_task(config: ExperimentConfig, task: int, domain: Domain | None = None) -> TaskData:
    """A task's ground truth, test states and performance scale (seeds ``(0, task)``, ``(4, task, x)``)."""
    domain = domain or config.make_domain()
    rng = rng_for(config.seed, 0, task)
    w_star = domain.random_weights(rng)
    states = [domain.random_state(rng) for _ in range(config.n_test_states)]
    if config.performance == "samples":
        test_phi = [
            domain.sample_trajectories(s, config.n_trajectories, rng_for(config.seed, 4, task, x)).phi
            for x, s in enumerate(states)
        ]
        rewards = [phi @ w_star for phi in test_phi]
        r_max, r_min = np.array([r.max() for r in rewards]), np.array([r.min() for r in rewards])
        return TaskData(task, w_star, states, *_finite_scale(domain, task, r_max, r_min), test_phi)
    r_max = np.array([domain.optimal_trajectory(s, w_star, rng).reward(w_star) for s in states])
    r_min = np.array([domain.least_optimal_trajectory(s, w_star, rng).reward(w_star) for s in states])
    return TaskData(task, w_star, states, *_finite_scale(domain, task, r_max, r_min))


def _finite_scale(domain: Domain, task: int, r_max: np.ndarray, r_min: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The performance scale, or a :class:`ConfigurationError` when a reward under ``w*`` is
    not finite (performance would be NaN in every record)."""
    bad = [x for x in range(len(r_max)) if not (math.isfinite(r_max[x]) and math.isfinite(r_min[x]))]
    if bad:
        raise ConfigurationError(
            f"{domain.name}: the rewards under w* of task {task} are not finite at test state(s) {bad} "
            f"(best {r_max[bad[0]]!r}, worst {r_min[bad[0]]!r}): the domain's features overflow or are NaN"
        )
    return r_max, r_min


def query_states(config: ExperimentConfig, domain: Domain, task: int, run: int) -> list:
    """The K query states of a run (seed ``(1, task, run)``; one state K times when static)."""
    rng = rng_for(config.seed, 1, task, run)
    if config.static_state:
        return [domain.random_state(rng)] * config.n_queries
    return [domain.random_state(rng) for _ in range(config.n_queries)]


def candidate_states(config: ExperimentConfig, domain: Domain, task: int, run: int, n: int) -> list[list]:
    """The candidate query states of a run beyond the first: for each of the K queries, ``n - 1``
    states drawn from seed ``(7, task, run, k)`` (in the static condition, those of k = 0 at every
    query: the robot chooses among the same S states throughout).  The first candidate is
    :func:`query_states`' state; the first ``m - 1`` of ``n - 1`` are those of ``m - 1``."""
    out = []
    for k in range(config.n_queries):
        rng = rng_for(config.seed, 7, task, run, 0 if config.static_state else k)
        out.append([domain.random_state(rng) for _ in range(n - 1)])
    return out


def _candidates(config, domain, unit, k: int, state, sample_set, extra: list, cache: dict | None) -> list:
    """Query k's candidates as (state, sample set) pairs: the run's own first, then ``extra``, whose
    sets (seed ``(8, task, run, k, j)``) the run's units in one process share through ``cache``."""
    out = [(state, sample_set)]
    for j, other in enumerate(extra, start=1):
        key = ("candidate", k, j, config.n_trajectories)
        drawn = None if cache is None else cache.get(key)
        if drawn is None:
            drawn = domain.sample_trajectories(other, config.n_trajectories,
                                               rng_for(config.seed, 8, unit.task, unit.run, k, j))
            if cache is not None and drawn.nbytes <= 1 << 20:
                cache[key] = drawn
        out.append((other, drawn))
    return out


def prepare_run(config: ExperimentConfig, task: int, run: int, domain: Domain | None = None) -> list:
    """The K sample sets of a run's query states, shared by its agents (seeds ``(3, task, run, k)``)."""
    domain = domain or config.make_domain()
    states = query_states(config, domain, task, run)
    return [
        domain.sample_trajectories(state, config.n_trajectories, rng_for(config.seed, 3, task, run, k))
        for k, state in enumerate(states)
    ]


def iter_units(config: ExperimentConfig) -> Iterator[Unit]:
    """Every unit of a resolved configuration, in a fixed order: by task, run, then
    agent, so the agents of a run come together and can share its sample sets."""
    for task in range(config.tasks):
        for run in range(config.runs):
            for agent in config.agents or ():
                yield Unit(agent, task, run)


def run_unit(
    config: ExperimentConfig,
    unit: Unit,
    *,
    domain: Domain | None = None,
    task_cache: dict | None = None,
    run_samples: list | None = None,
    belief_sampler=None,
    on_query: OnQuery | None = None,
    oracle_samples: dict | None = None,
) -> tuple[list[dict], dict]:
    """Algorithm 3 for one unit: K + 1 records (index 0 before any query) and timing info.

    The records' columns are described in :mod:`inquire_opt.running.records`;
    ``on_query(record)`` is called with a :class:`QueryRecord` after every query.

    ``config`` must be resolved.  ``task_cache`` (task -> :class:`TaskData`) saves
    recomputing a task's data for every agent and run; ``run_samples`` are the
    run's sample sets from :func:`prepare_run` (computed here when not given);
    ``belief_sampler`` reuses one belief sampler (and its compiled solvers) across units;
    ``oracle_samples`` is a dict shared by the units of one run, where the oracle keeps
    the run's common sample sets T' it draws (key ``(6, ...)``) for the next agent, and a
    state-choosing agent the candidate states' sample sets (key ``(8, ...)``).
    The records do not depend on which of these are given.
    """
    t0 = time.perf_counter()
    domain = domain or config.make_domain()
    cache = task_cache if task_cache is not None else {}
    if unit.task not in cache:
        cache[unit.task] = prepare_task(config, unit.task, domain)
    task: TaskData = cache[unit.task]
    states = query_states(config, domain, unit.task, unit.run)
    samples = run_samples if run_samples is not None else prepare_run(config, unit.task, unit.run, domain)
    if len(samples) != len(states):
        raise ConfigurationError(f"run_samples holds {len(samples)} sample sets for {len(states)} queries")
    stream = agent_spec(unit.agent).stream or unit.agent  # an agent paired with another shares its streams
    seq = np.random.SeedSequence(config.seed, spawn_key=(2, unit.task, unit.run, agent_key(stream)))
    agent_rng, teacher_rng, eval_rng = (np.random.Generator(np.random.PCG64(s)) for s in seq.spawn(3))
    agent = make_agent(
        unit.agent,
        domain,
        costs=config.costs,
        n_trajectories=config.n_trajectories,
        n_weights=config.n_weights,
        beta=config.beta,
        belief_sampler=belief_sampler if belief_sampler is not None else config.make_belief_sampler(),
        acquisition=config.acquisition,
        interactions=config.interactions,
        **dict(config.agent_options.get(unit.agent, {})),
    )
    stats_before = dict(getattr(domain, "stats", {}))
    teacher = config.make_teacher(domain, task.w_star)
    if callable(getattr(teacher, "share_samples", None)):  # the oracle: T' common to the run's agents
        teacher.share_samples(CommonSamples(config.seed, (6, unit.task, unit.run), cache=oracle_samples))
    # one start for all: every agent of a run begins from the same belief (key (5, task, run))
    initial = Belief.uniform(domain.dim, config.n_weights, rng_for(config.seed, 5, unit.task, unit.run))
    belief = agent.reset(agent_rng, initial=initial)

    def test_rewards(w_hat: np.ndarray) -> np.ndarray:
        if task.test_phi is not None:  # performance="samples": the best of each test state's set under w_hat
            return np.array([phi[int(np.argmax(phi @ w_hat))] @ task.w_star for phi in task.test_phi])
        return np.array([domain.optimal_trajectory(s, w_hat, eval_rng).reward(task.w_star) for s in task.test_states])

    def record(k: int, interaction: str, gain: float, cost: float, cumulative: float, selection=None,
               answer=None) -> dict:
        estimates = {"mean": belief.mean, "fit": belief.w_hat}
        perfs = {"mean": performance(test_rewards(estimates["mean"]), task.reward_min, task.reward_max)}
        # the two coincide before any feedback: one optimiser pass per test state, not two
        same = np.array_equal(estimates["mean"], estimates["fit"])
        perfs["fit"] = perfs["mean"] if same else performance(test_rewards(estimates["fit"]), task.reward_min,
                                                                task.reward_max)
        perf = perfs[config.estimate]
        return {
            "agent": unit.agent,
            "task": unit.task,
            "run": unit.run,
            "query": k,
            "interaction": interaction,
            "gain": gain,
            "cost": cost,
            "cumulative_cost": cumulative,
            "distance": distance(estimates[config.estimate], task.w_star),
            "performance": float(perf.mean()),
            "above_optimum": int(np.count_nonzero(perf > 1 + 1e-9)),
            "spread": belief.spread,
            "estimate_status": belief.info.get("estimate_status", ""),
            "distance_mean": distance(estimates["mean"], task.w_star),
            "distance_fit": distance(estimates["fit"], task.w_star),
            "performance_mean": float(perfs["mean"].mean()),
            "performance_fit": float(perfs["fit"].mean()),
            "estimate_iterations": int(belief.info.get("estimate_iterations", 0)),
            **query_columns(selection, answer, belief, task.w_star),
            # an agent with per-type betas (betas="estimate" or a mapping): each type's beta after query k
            **({"betas": json.dumps(belief.info["betas"], sort_keys=True)} if "betas" in belief.info else {}),
        }

    records = [record(0, "", 0.0, 0.0, 0.0)]
    cumulative = 0.0
    select_times: list[float] = []
    update_times: list[float] = []
    choosing = callable(getattr(agent, "select_state", None))  # chooses its query state too
    extra = candidate_states(config, domain, unit.task, unit.run, agent.n_states) if choosing else None
    candidate_seconds = 0.0  # drawing the extra candidates' sample sets (not in the selection's clock)
    for k, (state, sample_set) in enumerate(zip(states, samples), start=1):
        if choosing:
            tc = time.perf_counter()
            offered = _candidates(config, domain, unit, k - 1, state, sample_set, extra[k - 1], oracle_samples)
            summaries = [domain.describe_state(s) for s, _ in offered]
            candidate_seconds += time.perf_counter() - tc
        ts = time.perf_counter()
        if choosing:
            index, selection = agent.select_state(offered, agent_rng)
        else:
            selection = agent.select(state, agent_rng, samples=sample_set)
        select_times.append(time.perf_counter() - ts)
        answer = teacher.answer(selection.query, teacher_rng)
        tu = time.perf_counter()
        belief = agent.learn(selection.query, answer, agent_rng)
        update_times.append(time.perf_counter() - tu)
        cost = cost_of(config.costs, selection.query.kind)  # a skipped question costs its cost too
        cumulative += cost
        records.append(record(k, selection.query.interaction, selection.value, cost, cumulative, selection, answer))
        if choosing:  # which of the S candidates it chose, and what the domain says of them
            known = None not in summaries
            records[-1].update(state_index=index, state_candidates=len(offered),
                               state_summary=summaries[index] if known else None,
                               state_summary_mean=float(np.mean(summaries)) if known else None)
        if on_query is not None:
            on_query(QueryRecord(unit.agent, unit.task, unit.run, k, selection, answer, belief, records[-1],
                                 select_times[-1], update_times[-1]))
    timing = {
        "agent": unit.agent,
        "task": unit.task,
        "run": unit.run,
        "seconds": time.perf_counter() - t0,
        "select_seconds": sum(select_times),
        "update_seconds": sum(update_times),
        "query_select_seconds": select_times,  # the per-query clock: times.csv, not the records
        "query_update_seconds": update_times,
        **({"candidate_seconds": candidate_seconds} if choosing else {}),
        "correction_fallbacks": teacher.stats["correction_fallbacks"],
        "correction_short_samples": teacher.stats["correction_short_samples"],
    }
    asked = set(agent.interactions) | set(domain.interactions)
    noisy = [t for t in getattr(teacher, "noise", ()) if t in asked]
    timing.update({f"noise_{t}": teacher.stats[f"noise_{t}"] for t in noisy})  # its errors
    skipped = Counter(q.interaction for q in agent.skips)
    timing.update({f"skips_{t}": n for t, n in skipped.items()})  # the questions the teacher declined
    # the domain's own counters (optimiser fallbacks, unfinished searches, ...) for this unit
    for key, value in dict(getattr(domain, "stats", {})).items():
        if isinstance(value, (int, float)):
            timing[f"domain_{key}"] = value - stats_before.get(key, 0)
    return records, timing


def run_experiment(
    config: ExperimentConfig,
    *,
    on_query: OnQuery | None = None,
    on_unit: Callable[[Unit, list[dict], dict], None] | None = None,
) -> tuple[list[dict], list[dict]]:
    """Run every unit in order; returns (records, timings).  ``on_unit`` is called
    with each finished unit's records, so a caller can save them as they come."""
    config = config.resolve()
    domain = config.make_domain()
    belief_sampler = config.make_belief_sampler()
    cache: dict = {}
    records: list[dict] = []
    timings: list[dict] = []
    run_cache: dict = {}
    for unit in iter_units(config):
        key = (unit.task, unit.run)
        if key not in run_cache:
            run_cache.clear()  # units come run by run (iter_units): keep one run
            run_cache[key] = prepare_run(config, unit.task, unit.run, domain)
            oracle_cache: dict = {}  # the oracle's common sets of this run
        unit_records, timing = run_unit(
            config, unit, domain=domain, task_cache=cache, run_samples=run_cache[key], belief_sampler=belief_sampler, on_query=on_query,
            oracle_samples=oracle_cache
        )
        records += unit_records
        timings.append(timing)
        if on_unit is not None:
            on_unit(unit, unit_records, timing)
    return records, timings
