"""Campaigns: domain conditions x agents x tasks x runs, in parallel, resumable.

A campaign is the paper's whole evaluation (or any part of it) as one job:

- a **condition** is a domain in its static- or changing-state form
  (``lds_static``); each condition gets its own :class:`ExperimentConfig`
  from the campaign's shared settings, with the agents that apply to it;
- a **unit** is one learning run (condition, agent, task, run), seeded from the
  root seed alone (:mod:`inquire_opt.running.experiment`), so its records are the same
  whichever worker runs it, in whatever order;
- before the units, the agent-independent inputs are **prepared** once: each
  task's ground truth and test-state data (:func:`prepare_task`) and each
  run's sample sets (:func:`prepare_run`), shared by the run's agents.

Execution: ``backend="local"`` (joblib's loky worker processes on this
machine), ``"ray"`` (Ray tasks on a local Ray instance, or on a cluster
through ``RAY_ADDRESS``; ``pip install "inquire-opt[ray]"``) or ``"serial"``
(this process, no pickling).  Results are identical on all three.

Nothing is lost: every finished unit is written to ``units/CONDITION/AGENT-tT-rR.json``
under a temporary name and renamed into place, with the sha256 of its records.
:func:`run_campaign` on an existing folder resumes: it checks that ``campaign.json``
is this campaign, that every unit file is intact (complete, its own unit, its
checksum) and belongs to it (a damaged or foreign file is reported, never
overwritten; ``rerun_damaged`` moves damaged units aside to ``NAME.damaged`` and
reruns them), then runs only the missing units.  One process writes a folder at a
time (an OS lock on ``FOLDER/.lock``).  The folder's tables and figures are
rebuilt from the unit files, so a resumed campaign ends with exactly the records
of an uninterrupted one.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from inquire_opt._io import jsonable
from inquire_opt._validate import positive_int
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import plugin_snapshot
from inquire_opt.running.campaign_worker import _prepare_run_job, _prepare_task_job, _unit_job
from inquire_opt.running.config import (
    DEFAULTS_VERSION,
    CampaignConfig,
    CampaignError,
    ExperimentConfig,
    iter_campaign_units,
)
from inquire_opt.running.executors import check_backend, interrupts_ignored, make_executor
from inquire_opt.running.experiment import TaskData
from inquire_opt.running.store import CampaignFolder

__all__ = ["run_campaign", "CampaignResult"]


#: what changed in the code defaults at each :data:`~inquire_opt.running.config.DEFAULTS_VERSION`
DEFAULTS_CHANGED = "since version 2 a binary answer is judged against T \\ q, not fresh samples"


# --------------------------------------------------------------------------- the driver
def _config_json(cfg: ExperimentConfig) -> str:
    return json.dumps(cfg.to_json(), sort_keys=True, default=jsonable)


@dataclass
class CampaignResult:
    folder: Path
    records: list[dict]
    timings: list[dict]
    wall_seconds: float
    ran_units: int
    status: str


def run_campaign(
    config: CampaignConfig,
    out: str | os.PathLike,
    *,
    resume: bool = False,
    trusted: bool = True,
    workers: int = 1,
    backend: str = "local",
    on_progress: Callable[[int, int, str], None] | None = None,
    finish: Callable[[CampaignFolder, list[dict], list[dict]], object] | None = None,  # its value unused
    rerun_damaged: bool = False,
    progress=None,
) -> CampaignResult:
    """Run (or resume) ``config`` into the folder ``out``.

    ``workers`` processes (``backend`` "local" or "ray"; "serial" runs in this
    process).  ``on_progress(done, total, what)`` is called after every finished
    unit and prepared input.  ``finish(folder, records, timings)`` writes the
    derived tables and figures once every unit is done.  The folder is locked
    (``FOLDER/.lock``) for the whole call: a second process on it is refused.
    ``trusted=False``: ``config`` was read from a folder (a resume), so solver options
    that name files or change output are refused.  ``rerun_damaged`` (with ``resume``) moves damaged unit files aside to
    ``NAME.damaged`` and reruns them.  A Ctrl-C, a dead worker or a failing
    report stops the campaign with the finished units saved; the exception is
    re-raised after ``campaign.json`` records the status.  ``progress`` (a
    :class:`~inquire_opt.running.progress.Progress`) is told the plan, the key
    ``(condition, agent)`` and measured seconds of every step, so its time remaining
    is the expected cost of the remaining units, learned from the finished ones.
    The first run of every condition goes first, so every (condition, agent) cost
    is measured early (the order changes no record).
    """
    if not isinstance(config, CampaignConfig):
        hint = " (CampaignConfig.from_json(d) reads one from JSON)" if isinstance(config, dict) else ""
        raise ConfigurationError(f"run_campaign needs a CampaignConfig, got {type(config).__name__}{hint}")
    for name, fn in (("on_progress", on_progress), ("finish", finish)):
        if fn is not None and not callable(fn):
            raise ConfigurationError(f"run_campaign: {name} must be callable, got {type(fn).__name__} {fn!r:.40}")
    if out is None or not str(out).strip():
        raise ConfigurationError("run_campaign: out is empty; give the campaign folder's path")
    positive_int("workers", workers, 1)
    experiments = config.experiments()
    check_backend(backend)  # an unknown backend, or Ray missing: before anything is written
    if rerun_damaged and not resume:
        raise ConfigurationError("rerun_damaged applies to a resumed campaign only")
    folder = CampaignFolder(out)
    done = folder.start(config, resume=resume, rerun_damaged=rerun_damaged)  # locks the folder
    try:
        return _run_locked(
            config, experiments, folder, done, resume, workers, backend, on_progress, finish, trusted, progress
        )
    finally:
        folder.close()


def _run_locked(
    config, experiments, folder, done, resume, workers, backend, on_progress, finish, trusted=True, bar=None
) -> CampaignResult:
    """Run the units of ``experiments`` not in ``done`` in the locked ``folder``, then collect and
    report; an interrupt or a failure leaves the folder's status saying so (its finished units kept)."""
    fingerprint = folder.campaign_id
    all_units = list(iter_campaign_units(experiments))
    todo = [u for u in all_units if u.key not in done]
    if resume and todo:
        _check_defaults_version(folder, folder.read_meta(), len(todo))
    plan = _Plan.of(experiments, todo, plugin_snapshot(), trusted)  # the caller's runtime plugins, for the workers
    todo = _first_runs_first(todo)
    counter = _Counter(plan.total(todo), on_progress, bar)
    executor = None
    try:
        executor = make_executor(backend, workers)
        if bar is not None:
            bar.plan(
                [("prepare task", json.loads(ident[0])["domain"]) for ident, _ in plan.task_jobs]
                + [("sample run", c) for c, _, _ in plan.run_keys]
                + [(u.condition, u.agent) for u in todo],
                parallel=executor.parallelism,
            )
        tasks, runs = _prepare(executor, plan, counter)
        _run_units(executor, plan, todo, tasks, runs, folder, fingerprint, counter)
        executor.close()
        executor = None
        wall = time.perf_counter() - counter.started
        records, timings = folder.collect(experiments, fingerprint)
        if finish is not None:
            finish(folder, records, timings)  # the report: inside the error handling too
        meta = folder.read_meta()
        previous = meta.get("wall_seconds", 0.0) if resume else 0.0
        wall_total = (float(previous) if isinstance(previous, (int, float)) else 0.0) + wall
        folder.write_meta(config, status="finished", wall_seconds=wall_total, total_units=len(all_units))
    except KeyboardInterrupt:
        with interrupts_ignored():  # a second signal does not break the clean-up
            if executor is not None:
                executor.close(kill=True)
                executor = None
            _write_status(folder, config, "interrupted", len(done) + counter.ran, len(all_units))
        raise
    except Exception as exc:
        with interrupts_ignored():
            if executor is not None:
                executor.close(kill=True)
                executor = None
            _write_status(
                folder, config, f"failed: {type(exc).__name__}: {exc}"[:300], len(done) + counter.ran, len(all_units)
            )
        raise
    finally:
        if executor is not None:
            executor.close()
    return CampaignResult(folder.path, records, timings, wall, counter.ran, "finished")


def _check_defaults_version(folder: CampaignFolder, meta: dict, missing: int) -> None:
    """A :class:`CampaignError` when the folder was started under other code defaults: its missing
    units would not match its finished ones."""
    made_with = meta.get("defaults_version", 1)
    if meta and made_with != DEFAULTS_VERSION:
        commit = (meta.get("provenance") or {}).get("git_commit") or "unknown"
        raise CampaignError(
            f"{str(folder.path)!r} was started under the code defaults of version {made_with} (last written by "
            f"commit {commit}); this code has version {DEFAULTS_VERSION} ({DEFAULTS_CHANGED}), so its "
            f"{missing} missing units would be made differently: finish it with the code that started it, "
            "or start a new folder"
        )


@dataclass(frozen=True)
class _Plan:
    """What the workers are sent: each condition's setup, and the tasks and runs to prepare."""

    setups: dict  # condition -> (configuration JSON, plugins, trusted)
    identity: dict  # condition -> the setup of its tasks (no state condition, no agents)
    task_keys: list  # (condition, task) of the units to do
    task_jobs: list  # (identity, task), once for the conditions that share a task
    run_keys: list  # (condition, task, run) of the units to do

    @classmethod
    def of(cls, experiments: dict, todo: list, plugins: tuple, trusted) -> _Plan:
        order = list(experiments)
        setups = {c: (_config_json(cfg), plugins, trusted) for c, cfg in experiments.items()}
        task_keys = sorted({(u.condition, u.task) for u in todo}, key=lambda k: (order.index(k[0]), k[1]))
        # a task does not depend on the state condition or the agents: lds_static and lds_changing share theirs
        identity = {
            c: (_config_json(replace(cfg, static_state=False, agents=())), plugins, trusted)
            for c, cfg in experiments.items()
        }
        task_jobs = list(dict.fromkeys((identity[c], t) for c, t in task_keys))
        run_keys = sorted({(u.condition, u.task, u.run) for u in todo}, key=lambda k: (order.index(k[0]), k[1], k[2]))
        return cls(setups, identity, task_keys, task_jobs, run_keys)

    def total(self, todo: list) -> int:
        """The steps progress counts: tasks prepared, runs sampled, units run."""
        return len(self.task_jobs) + len(self.run_keys) + len(todo)


class _Counter:
    """Progress over a campaign's steps (``on_progress(count, total, what)`` and the bar), and the
    units run so far."""

    def __init__(self, total: int, on_progress, bar) -> None:
        self.total, self.on_progress, self.bar = total, on_progress, bar
        self.count = self.ran = 0
        self.started = time.perf_counter()

    def __call__(self, what: str, key=None, seconds=None) -> None:
        self.count += 1
        if self.on_progress is not None:
            self.on_progress(self.count, self.total, what)
        if self.bar is not None:
            self.bar.advance(status=what, key=key, seconds=seconds)


def _prepare(executor, plan: _Plan, progress: _Counter) -> tuple[dict, dict]:
    """The tasks, (condition, task) -> :class:`TaskData` (each shared task prepared once), and the
    runs' sample sets, (condition, task, run) -> list, prepared by the workers in one stream: a run's
    sets do not need its task, so no worker waits for a long task while others finish theirs."""
    calls: list[tuple[Callable, tuple]] = [(_prepare_task_job, (ident, t)) for ident, t in plan.task_jobs]
    calls += [(_prepare_run_job, (plan.setups[c], t, r)) for c, t, r in plan.run_keys]
    prepared: dict[tuple, TaskData] = {}
    runs: dict[tuple[str, int, int], list] = {}
    n_tasks = len(plan.task_jobs)
    for i, (data, seconds) in executor.map_unordered(calls):
        if i < n_tasks:
            prepared[plan.task_jobs[i]] = data
            name = json.loads(plan.task_jobs[i][0][0])["domain"]
            progress(f"prepared task {plan.task_jobs[i][1]} of {name}", ("prepare task", name), seconds)
        else:
            key = plan.run_keys[i - n_tasks]
            runs[key] = data
            progress(f"sampled run {key[2]} of {key[0]}", ("sample run", key[0]), seconds)
    return {(c, t): prepared[(plan.identity[c], t)] for c, t in plan.task_keys}, runs


def _run_units(
    executor, plan: _Plan, todo: list, tasks: dict, runs: dict, folder: CampaignFolder, fingerprint, progress: _Counter
) -> None:
    """Every unit of ``todo`` on the workers, each written to the folder as it finishes; a run's sample
    sets are freed when its last unit is done."""
    remaining = {k: 0 for k in plan.run_keys}
    for u in todo:
        remaining[(u.condition, u.task, u.run)] += 1
    calls = [
        (_unit_job, (plan.setups[u.condition], u, tasks[(u.condition, u.task)], runs[(u.condition, u.task, u.run)]))
        for u in todo
    ]
    for _, (unit, records, timing) in executor.map_unordered(calls):
        folder.write_unit(fingerprint, unit, records, timing)
        progress.ran += 1
        key = (unit.condition, unit.task, unit.run)
        remaining[key] -= 1
        if remaining[key] == 0:
            runs.pop(key, None)  # free the run's sample sets
        progress(f"{unit.key} {timing['seconds']:.0f}s", (unit.condition, unit.agent), timing["seconds"])


def _first_runs_first(units: list) -> list:
    """The units of each condition's first (task, run) first, then the rest, each part in
    its order (a run's agents stay together, so a worker's oracle sets serve its next agent)."""
    first: dict = {}
    for u in units:
        first.setdefault(u.condition, (u.task, u.run))
    return sorted(units, key=lambda u: (u.task, u.run) != first[u.condition])


def _write_status(folder: CampaignFolder, config: CampaignConfig, status: str, finished: int, total: int) -> None:
    try:
        folder.write_meta(config, status=status, finished_units=finished, total_units=total)
    except OSError:  # the folder itself is failing (disk full, removed): the original error matters more
        pass
