"""Algorithm 3: learning runs over tasks, agents and runs, with per-query records.

Seeding: every random draw comes from generators derived from one root seed
by ``numpy.random.SeedSequence(seed, spawn_key=...)`` keys that name what they
are for (the first element a :class:`~inquire_opt.running.seeds.SeedKey`: ``TASK`` 0,
``QUERY_STATES`` 1, ``AGENT`` 2, ``QUERY_SAMPLES`` 3, ``TEST_SAMPLES`` 4,
``INITIAL_BELIEF`` 5, ``ORACLE_SAMPLES`` 6, ``CANDIDATE_STATES`` 7,
``CANDIDATE_SAMPLES`` 8), so the records do not depend on the order units run in:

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
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import SKIP, Belief
from inquire_opt.core.metrics import distance, performance
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import agent_spec, make_agent
from inquire_opt.learning.asking import AskingOptions
from inquire_opt.learning.batch import select_batch
from inquire_opt.learning.stopping import Stopping
from inquire_opt.running.config import PERFORMANCE_MODES, ExperimentConfig
from inquire_opt.running.guard import guard_domain, guard_teacher
from inquire_opt.running.records import RECORD_FIELDS, OnQuery, QueryRecord, query_columns
from inquire_opt.running.seeds import SeedKey, agent_key, rng_for, seed_sequence
from inquire_opt.running.tasks import TaskData, _candidates, candidate_states, prepare_run, prepare_task, query_states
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
    on_agent: Callable[[Any, np.random.Generator], None] | None = None,
) -> tuple[list[dict], dict]:
    """Algorithm 3 for one unit: K + 1 records (index 0 before any query) and timing info.

    The records' columns are described in :mod:`inquire_opt.running.records`;
    ``on_query(record)`` is called with a :class:`QueryRecord` after every query.

    ``config`` must be resolved.  ``task_cache`` (task -> :class:`TaskData`) saves
    recomputing a task's data for every agent and run; ``run_samples`` are the
    run's sample sets from :func:`prepare_run` (computed here when not given);
    ``belief_sampler`` reuses one belief sampler (and its compiled solvers) across units;
    ``oracle_samples`` is a dict shared by the units of one run, where the oracle keeps
    the run's common sample sets T' it draws (key ``(SeedKey.ORACLE_SAMPLES, ...)``) for the next agent, and a
    state-choosing agent the candidate states' sample sets (key ``(SeedKey.CANDIDATE_SAMPLES, ...)``).
    The records do not depend on which of these are given.
    ``on_agent(agent, agent_rng)`` is called once, after the agent's reset and before its
    first selection (the study app's speculation reads and restores the agent's state).
    """
    _check_call("run_unit", config, on_query)
    if not isinstance(unit, Unit):
        raise ConfigurationError(f"run_unit needs a Unit(agent, task, run), got {type(unit).__name__} {unit!r:.60}")
    t0 = time.perf_counter()
    domain = guard_domain(domain or config.make_domain(), config.domain)
    cache = task_cache if task_cache is not None else {}
    if unit.task not in cache:
        cache[unit.task] = prepare_task(config, unit.task, domain)
    task: TaskData = cache[unit.task]
    states = query_states(config, domain, unit.task, unit.run)
    samples = run_samples if run_samples is not None else prepare_run(config, unit.task, unit.run, domain)
    if len(samples) != len(states):
        raise ConfigurationError(f"run_samples holds {len(samples)} sample sets for {len(states)} queries")
    stream = agent_spec(unit.agent).stream or unit.agent  # an agent paired with another shares its streams
    seq = seed_sequence(config.seed, SeedKey.AGENT, unit.task, unit.run, agent_key(stream))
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
    teacher = guard_teacher(config.make_teacher(domain, task.w_star), config.teacher)
    if callable(getattr(teacher, "share_samples", None)):  # the oracle: T' common to the run's agents
        common = (SeedKey.ORACLE_SAMPLES, unit.task, unit.run)
        teacher.share_samples(CommonSamples(config.seed, common, cache=oracle_samples))
    # one start for all: every agent of a run begins from the same belief (key (INITIAL_BELIEF, task, run))
    start = rng_for(config.seed, SeedKey.INITIAL_BELIEF, unit.task, unit.run)
    initial = Belief.uniform(domain.dim, config.n_weights, start)
    belief = agent.reset(agent_rng, initial=initial)
    if on_agent is not None:
        on_agent(agent, agent_rng)

    def test_rewards(w_hat: np.ndarray) -> np.ndarray:
        if task.test_phi is not None:  # performance="samples": the best of each test state's set under w_hat
            return np.array([phi[int(np.argmax(phi @ w_hat))] @ task.w_star for phi in task.test_phi])
        return np.array([domain.optimal_trajectory(s, w_hat, eval_rng).reward(task.w_star) for s in task.test_states])

    def record(k: int, interaction: str, gain: float, cost: float, cumulative: float, selection=None,
               answer=None, belief: Belief = belief) -> dict:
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
    asking = AskingOptions.from_mapping(config.asking)
    if choosing and asking.batch > 1:
        raise ConfigurationError(f"{unit.agent} chooses its query state: it asks one question at a time (batch 1)")
    stopping = Stopping(asking.stop)
    stopping.start(belief)
    k = n_batches = 0
    while k < len(states) and stopping.reason is None:
        state, sample_set = states[k], samples[k]
        if choosing:
            tc = time.perf_counter()
            offered = _candidates(config, domain, unit, k, state, sample_set, extra[k], oracle_samples)
            summaries = [domain.describe_state(s) for s, _ in offered]
            candidate_seconds += time.perf_counter() - tc
        ts = time.perf_counter()
        if choosing:
            index, selection = agent.select_state(offered, agent_rng)
            batch = [(k, selection)]
        elif asking.batch == 1:
            batch = [(k, agent.select(state, agent_rng, samples=sample_set))]
        else:  # B questions from the batch's B query states' sample sets, pooled
            chunk = range(k, min(k + asking.batch, len(states)))
            picked = select_batch(agent, [(states[i], samples[i]) for i in chunk], len(chunk), agent_rng,
                                  method=asking.batch_method, scenarios=asking.batch_scenarios)
            batch = [(chunk[j], sel) for j, sel in picked]
        seconds = time.perf_counter() - ts
        asked = []  # (selection, answer, cost, cumulative cost, sample set index)
        for position, (set_index, selection) in enumerate(batch):
            cost = cost_of(config.costs, selection.query.kind)  # a skipped question costs its cost too
            if stopping and stopping.before(selection.values if position == 0 else None, agent.answer_probability,
                                            lambda name: cost_of(config.costs, name), cost, cumulative):
                break
            answer = teacher.answer(selection.query, teacher_rng)
            cumulative += cost
            asked.append((selection, answer, cost, cumulative, set_index))
        tu = time.perf_counter()
        beliefs: list[Belief] = []
        if asked:
            n_batches += 1
            before = belief
            belief = agent.learn_many([(sel.query, answer) for sel, answer, *_ in asked], agent_rng)
            beliefs = [before] * (len(asked) - 1) + [belief]  # the belief changes once, after the batch
            if stopping:
                stopping.after(belief, any(a is not SKIP for _, a, *_ in asked))
        update_seconds = time.perf_counter() - tu
        for position, ((selection, answer, cost, total, set_index), shown_belief) in enumerate(zip(asked, beliefs)):
            k += 1
            select_times.append(seconds if position == 0 else 0.0)  # the batch's clock on its first and last
            update_times.append(update_seconds if position == len(asked) - 1 else 0.0)
            records.append(record(k, selection.query.interaction, selection.value, cost, total, selection, answer,
                                  belief=shown_belief))
            if asking.batch > 1:  # which batch, and which query state's sample set T the query came from
                records[-1].update(batch=n_batches, batch_set=set_index + 1)
            if choosing:  # which of the S candidates it chose, and what the domain says of them
                known = None not in summaries
                records[-1].update(state_index=index, state_candidates=len(offered),
                                   state_summary=summaries[index] if known else None,
                                   state_summary_mean=float(np.mean(summaries)) if known else None)
            if on_query is not None:
                on_query(QueryRecord(unit.agent, unit.task, unit.run, k, selection, answer, shown_belief, records[-1],
                                     select_times[-1], update_times[-1]))
    if stopping:  # why the run ended, in its last record and its timing
        records[-1]["stop"] = stopping.reason or "queries"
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
        **({"stop_reason": records[-1]["stop"], "stop_query": k,
            **{f"stop_{m}": v for m, v in stopping.measures.items()}} if stopping else {}),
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


def _check_call(function: str, config, on_query) -> None:
    """A :class:`ConfigurationError` unless ``config`` is an :class:`ExperimentConfig` and ``on_query``
    None or callable."""
    if not isinstance(config, ExperimentConfig):
        hint = " (build one with ExperimentConfig(**d) or ExperimentConfig.from_json(d))" if isinstance(config, dict) else ""
        raise ConfigurationError(f"{function} needs an ExperimentConfig, got {type(config).__name__}{hint}")
    if on_query is not None and not callable(on_query):
        raise ConfigurationError(f"{function}: on_query must be callable (it is called with each QueryRecord), got "
                                 f"{type(on_query).__name__} {on_query!r:.40}")


def run_experiment(
    config: ExperimentConfig,
    *,
    on_query: OnQuery | None = None,
    on_unit: Callable[[Unit, list[dict], dict], None] | None = None,
) -> tuple[list[dict], list[dict]]:
    """Run every unit in order; returns (records, timings).  ``on_unit`` is called
    with each finished unit's records, so a caller can save them as they come."""
    _check_call("run_experiment", config, on_query)
    if on_unit is not None and not callable(on_unit):
        raise ConfigurationError(f"run_experiment: on_unit must be callable (unit, records, timing), got "
                                 f"{type(on_unit).__name__} {on_unit!r:.40}")
    config = config.resolve()
    domain = guard_domain(config.make_domain(), config.domain)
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
