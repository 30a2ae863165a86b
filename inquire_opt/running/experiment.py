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

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import PERFORMANCE_MODES, ExperimentConfig
from inquire_opt.running.guard import guard_domain
from inquire_opt.running.records import RECORD_FIELDS, OnQuery, QueryRecord
from inquire_opt.running.tasks import TaskData, candidate_states, prepare_run, prepare_task, query_states
from inquire_opt.running.unit_run import UnitRun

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
    return UnitRun(
        config,
        unit,
        domain=domain,
        task_cache=task_cache,
        run_samples=run_samples,
        belief_sampler=belief_sampler,
        on_query=on_query,
        oracle_samples=oracle_samples,
        on_agent=on_agent,
    ).run()


def _check_call(function: str, config, on_query) -> None:
    """A :class:`ConfigurationError` unless ``config`` is an :class:`ExperimentConfig` and ``on_query``
    None or callable."""
    if not isinstance(config, ExperimentConfig):
        hint = (
            " (build one with ExperimentConfig(**d) or ExperimentConfig.from_json(d))"
            if isinstance(config, dict)
            else ""
        )
        raise ConfigurationError(f"{function} needs an ExperimentConfig, got {type(config).__name__}{hint}")
    if on_query is not None and not callable(on_query):
        raise ConfigurationError(
            f"{function}: on_query must be callable (it is called with each QueryRecord), got "
            f"{type(on_query).__name__} {on_query!r:.40}"
        )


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
        raise ConfigurationError(
            f"run_experiment: on_unit must be callable (unit, records, timing), got "
            f"{type(on_unit).__name__} {on_unit!r:.40}"
        )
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
            config,
            unit,
            domain=domain,
            task_cache=cache,
            run_samples=run_cache[key],
            belief_sampler=belief_sampler,
            on_query=on_query,
            oracle_samples=oracle_cache,
        )
        records += unit_records
        timings.append(timing)
        if on_unit is not None:
            on_unit(unit, unit_records, timing)
    return records, timings
