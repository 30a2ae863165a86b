"""A task's and a run's inputs that do not depend on the agent (seeds: :mod:`inquire_opt.running.experiment`).

:func:`prepare_task` (``w*``, the test states and the performance scale), :func:`query_states`,
:func:`candidate_states` and :func:`prepare_run` (the run's sample sets) are pure functions of the
configuration, so a campaign computes them once and hands them to its workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.seeds import SeedKey, rng_for

__all__ = ["TaskData", "prepare_task", "query_states", "candidate_states", "prepare_run"]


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
    rng = rng_for(config.seed, SeedKey.TASK, task)
    w_star = domain.random_weights(rng)
    states = [domain.random_state(rng) for _ in range(config.n_test_states)]
    if config.performance == "samples":
        test_phi = [
            domain.sample_trajectories(
                s, config.n_trajectories, rng_for(config.seed, SeedKey.TEST_SAMPLES, task, x)
            ).phi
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
    rng = rng_for(config.seed, SeedKey.QUERY_STATES, task, run)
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
        rng = rng_for(config.seed, SeedKey.CANDIDATE_STATES, task, run, 0 if config.static_state else k)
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
            rng = rng_for(config.seed, SeedKey.CANDIDATE_SAMPLES, unit.task, unit.run, k, j)
            drawn = domain.sample_trajectories(other, config.n_trajectories, rng)
            if cache is not None and drawn.nbytes <= 1 << 20:
                cache[key] = drawn
        out.append((other, drawn))
    return out


def prepare_run(config: ExperimentConfig, task: int, run: int, domain: Domain | None = None) -> list:
    """The K sample sets of a run's query states, shared by its agents (seeds ``(3, task, run, k)``)."""
    domain = domain or config.make_domain()
    states = query_states(config, domain, task, run)
    return [
        domain.sample_trajectories(
            state, config.n_trajectories, rng_for(config.seed, SeedKey.QUERY_SAMPLES, task, run, k)
        )
        for k, state in enumerate(states)
    ]
