"""What a campaign's worker process runs (:mod:`inquire_opt.running.campaign` sends it).

Every job gets its condition's setup, ``(configuration JSON, plugin snapshot, trusted)``;
the domain and belief sampler it builds from it are kept per process (:func:`_worker_parts`),
and so are the oracle's common sample sets of the last few runs (:func:`_oracle_sets`), for
a run's next agent on the same worker.  The jobs return what they made and the seconds it
took; the records do not depend on which worker runs a job.
"""

from __future__ import annotations

import json
import os
import time

from inquire_opt.registry import install_plugins
from inquire_opt.running.config import CampaignUnit, ExperimentConfig
from inquire_opt.running.experiment import TaskData, Unit, prepare_run, prepare_task, run_unit
from inquire_opt.running.guard import guard_domain

__all__: list[str] = []  # private to inquire_opt.running.campaign

_WORKER: dict[str, tuple] = {}


def _worker_parts(setup: tuple[str, tuple, bool]) -> tuple:
    """The configuration, domain and belief sampler of a configuration, built once per process.
    ``setup`` is ``(configuration JSON, plugin snapshot, trusted)``: the plugins the caller
    registered at run time are installed first, so a worker sees what the caller saw."""
    config_json, plugins, trusted = setup
    install_plugins(plugins)
    parts = _WORKER.get(config_json)
    if parts is None:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        cfg = ExperimentConfig.from_json(json.loads(config_json))
        parts = (cfg, guard_domain(cfg.make_domain(), cfg.domain), cfg.make_belief_sampler(trusted=trusted))
        if len(_WORKER) > 8:
            _WORKER.clear()
        _WORKER[config_json] = parts
    return parts


def _prepare_task_job(setup: tuple, task: int) -> tuple[TaskData, float]:
    cfg, domain, _ = _worker_parts(setup)
    t0 = time.perf_counter()
    return prepare_task(cfg, task, domain), time.perf_counter() - t0


def _prepare_run_job(setup: tuple, task: int, run: int) -> tuple[list, float]:
    cfg, domain, _ = _worker_parts(setup)
    t0 = time.perf_counter()
    return prepare_run(cfg, task, run, domain), time.perf_counter() - t0


#: (configuration JSON, task, run) -> the oracle's common sample sets of that run drawn in
#: this process, for the run's next agent here (the last few runs only)
_ORACLE_SETS: dict[tuple, dict] = {}


def _oracle_sets(setup: tuple, task: int, run: int) -> dict:
    key = (setup[0], task, run)
    sets = _ORACLE_SETS.pop(key, None)
    if sets is None:
        sets = {}
        while len(_ORACLE_SETS) >= 3:
            _ORACLE_SETS.pop(next(iter(_ORACLE_SETS)))
    _ORACLE_SETS[key] = sets  # most recently used last
    return sets


def _unit_job(setup: tuple, unit: CampaignUnit, task: TaskData, samples: list) -> tuple[CampaignUnit, list, dict]:
    cfg, domain, belief_sampler = _worker_parts(setup)
    records, timing = run_unit(
        cfg,
        Unit(unit.agent, unit.task, unit.run),
        domain=domain,
        task_cache={unit.task: task},
        run_samples=samples,
        belief_sampler=belief_sampler,
        oracle_samples=_oracle_sets(setup, unit.task, unit.run),
    )
    return unit, records, timing
