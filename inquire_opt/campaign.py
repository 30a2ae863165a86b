"""Campaigns: domain conditions x agents x tasks x runs, in parallel, resumable.

A campaign is the paper's whole evaluation (or any part of it) as one job:

- a **condition** is a domain in its static- or changing-state form
  (``lds_static``); each condition gets its own :class:`ExperimentConfig`
  from the campaign's shared settings, with the agents that apply to it;
- a **unit** is one learning run (condition, agent, task, run), seeded from the
  root seed alone (:mod:`inquire_opt.experiment`), so its records are the same
  whichever worker runs it, in whatever order;
- before the units, the agent-independent inputs are **prepared** once: each
  task's ground truth and test-state data (:func:`prepare_task`) and each
  run's sample sets (:func:`prepare_run`), shared by the run's agents.

Execution: ``backend="local"`` (joblib's loky worker processes on this
machine), ``"ray"`` (Ray tasks on a local Ray instance, or on a cluster
through ``RAY_ADDRESS``; ``pip install "inquire-opt[ray]"``) or ``"serial"``
(this process, no pickling).  Results are identical on all three.

Nothing is lost: every finished unit is written to ``units/CONDITION/AGENT-tT-rR.json``
under a temporary name and renamed into place.  :func:`run_campaign` on an
existing folder resumes: it checks that ``campaign.json`` is this campaign,
that every unit file is intact and belongs to it (a corrupt or foreign file is
reported, never overwritten), then runs only the missing units.  The folder's
tables and figures are rebuilt from the unit files, so a resumed campaign ends
with exactly the records of an uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from .agents import PAPER_AGENTS, agent_spec
from .errors import ConfigurationError, InquireError
from .experiment import RECORD_FIELDS, ExperimentConfig, TaskData, Unit, prepare_run, prepare_task, run_unit
from .results import atomic_write_text

__all__ = [
    "Condition",
    "CampaignConfig",
    "CampaignUnit",
    "CampaignFolder",
    "CampaignError",
    "run_campaign",
    "BACKENDS",
    "CAMPAIGN_RECORD_FIELDS",
    "agent_applies",
]

FORMAT = "inquire-opt campaign v1"
UNIT_FORMAT = "inquire-opt unit v1"
BACKENDS = ("local", "ray", "serial")
CAMPAIGN_RECORD_FIELDS = ("condition",) + RECORD_FIELDS


class CampaignError(InquireError):
    """A run folder that cannot be resumed as asked (another campaign, damaged files)."""


@dataclass(frozen=True)
class Condition:
    """A domain in its static- or changing-state condition (domains without a state have one)."""

    domain: str
    static_state: bool = False

    @property
    def name(self) -> str:
        base = self.domain.replace("-", "_")
        if self.domain == "parameter-estimation":
            return base
        return f"{base}_{'static' if self.static_state else 'changing'}"

    @classmethod
    def parse(cls, name: str) -> "Condition":
        """``lds_static`` / ``lander_changing`` / ``parameter_estimation`` -> Condition."""
        text = name.strip().replace("_", "-")
        for suffix, static in (("-static", True), ("-changing", False)):
            if text.endswith(suffix):
                return cls(text[: -len(suffix)], static)
        return cls(text, False)


def agent_applies(agent: str, domain) -> bool:
    """Whether ``agent`` can run on ``domain`` (every type it asks is offered)."""
    spec = agent_spec(agent)
    types = spec.interactions if spec.interactions is not None else domain.interactions
    return all(t in domain.interactions for t in types)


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
            agents = tuple(a for a in self.agents if agent_applies(a, domain))
            if not agents:
                raise ConfigurationError(f"none of the agents {list(self.agents)} applies to {cond.name}")
            out[cond.name] = replace(probe, agents=agents).resolve()
        return out

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "name": self.name,
            "conditions": [asdict(c) for c in self.conditions],
            "agents": list(self.agents),
            "base": json.loads(json.dumps(dict(self.base), default=_jsonable)),
            "domain_options": json.loads(json.dumps({k: dict(v) for k, v in self.domain_options.items()}, default=_jsonable)),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "CampaignConfig":
        if d.get("format") != FORMAT:
            raise CampaignError(f"not an inquire-opt campaign (format {d.get('format')!r}, expected {FORMAT!r})")
        return cls(
            conditions=tuple(Condition(**c) for c in d["conditions"]),
            agents=tuple(d["agents"]),
            base=dict(d.get("base", {})),
            name=d.get("name", "campaign"),
            domain_options=dict(d.get("domain_options", {})),
        )

    def fingerprint(self) -> str:
        """A hash of everything that determines the records."""
        experiments = {k: v.to_json() for k, v in self.experiments().items()}
        text = json.dumps(experiments, sort_keys=True, default=_jsonable)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _jsonable(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, (set, frozenset)):
        return sorted(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def iter_campaign_units(experiments: Mapping[str, ExperimentConfig]) -> Iterator[CampaignUnit]:
    """Every unit, in the campaign's fixed order (condition, task, run, agent)."""
    for cond, cfg in experiments.items():
        for task in range(cfg.tasks):
            for run in range(cfg.runs):
                for agent in cfg.agents or ():
                    yield CampaignUnit(cond, agent, task, run)


# --------------------------------------------------------------------------- the run folder
_TMP = re.compile(r"^\..+\.\d+\.tmp$")
#: files and folders of a campaign folder besides the unit files; all rebuilt from the units
_DERIVED = {"campaign.json", "records.csv", "units.csv", "auc.csv", "auc.md", "figures", "units"}


class CampaignFolder:
    """A campaign's run folder: ``campaign.json``, ``units/``, and the tables and
    figures derived from the units."""

    def __init__(self, path: "str | os.PathLike") -> None:
        self.path = Path(path)

    # ---- set-up
    def start(self, config: CampaignConfig, *, resume: bool) -> set[str]:
        """Create the folder (``resume=False``: it must be empty or absent) or check it
        (``resume=True``); returns the keys of the units already finished."""
        meta = self.path / "campaign.json"
        if not resume:
            if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
                raise ConfigurationError(
                    f"output folder {str(self.path)!r} exists and is not empty; choose another --out or use --resume"
                )
            self.path.mkdir(parents=True, exist_ok=True)
            self.write_meta(config, status="running")
            return set()
        if not meta.is_file():
            raise CampaignError(f"{str(self.path)!r} has no campaign.json: it is not a campaign folder to resume")
        saved = self.read_meta()
        if saved.get("fingerprint") != config.fingerprint():
            raise CampaignError(
                f"{str(self.path)!r} holds another campaign (fingerprint {saved.get('fingerprint')} vs "
                f"{config.fingerprint()}): resume it with its own settings, or choose another --out"
            )
        return self.scan(config)

    def write_meta(self, config: CampaignConfig, status: str, **extra: Any) -> None:
        body = {**config.to_json(), "fingerprint": config.fingerprint(), "status": status, **extra}
        atomic_write_text(self.path / "campaign.json", json.dumps(body, indent=2, default=_jsonable) + "\n")

    def read_meta(self) -> dict:
        try:
            return json.loads((self.path / "campaign.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise CampaignError(f"{self.path / 'campaign.json'} is unreadable or corrupt ({exc}); not touching it")

    def config(self) -> CampaignConfig:
        return CampaignConfig.from_json(self.read_meta())

    # ---- units
    def write_unit(self, config_fingerprint: str, unit: CampaignUnit, records: list[dict], timing: dict) -> None:
        body = {
            "format": UNIT_FORMAT,
            "campaign": config_fingerprint,
            "unit": asdict(unit),
            "records": records,
            "timing": timing,
        }
        atomic_write_text(self.path / unit.relpath, json.dumps(body, default=_jsonable) + "\n")

    def read_unit(self, unit: CampaignUnit, fingerprint: str) -> tuple[list[dict], dict]:
        path = self.path / unit.relpath
        try:
            body = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise CampaignError(f"{path} is corrupt ({exc}); move it away to rerun that unit") from None
        problem = _unit_problem(body, unit, fingerprint)
        if problem:
            raise CampaignError(f"{path} {problem}; move it away to rerun that unit")
        return body["records"], body["timing"]

    def scan(self, config: CampaignConfig) -> set[str]:
        """Check every file under the folder; return the finished units' keys.
        Raises :class:`CampaignError` listing every corrupt or foreign file."""
        experiments = config.experiments()
        fingerprint = config.fingerprint()
        expected = {u.relpath: u for u in iter_campaign_units(experiments)}
        problems: list[str] = []
        done: set[str] = set()
        for path in sorted(self.path.rglob("*")):
            rel = path.relative_to(self.path).as_posix()
            top = rel.split("/", 1)[0]
            if path.is_dir():
                if top not in _DERIVED or (top == "units" and rel.count("/") == 1 and path.name not in experiments):
                    problems.append(f"{rel}/: a folder this campaign does not write")
                continue
            if _TMP.match(path.name):
                path.unlink()  # an interrupted write of ours: the unit it belonged to is rerun
                continue
            if top != "units":
                if top not in _DERIVED:
                    problems.append(f"{rel}: a file this campaign does not write")
                continue
            unit = expected.get(rel)
            if unit is None:
                problems.append(f"{rel}: not a unit of this campaign")
                continue
            try:
                body = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                problems.append(f"{rel}: corrupt ({type(exc).__name__})")
                continue
            problem = _unit_problem(body, unit, fingerprint)
            if problem:
                problems.append(f"{rel}: {problem}")
                continue
            done.add(unit.key)
        if problems:
            listing = "\n  ".join(problems)
            raise CampaignError(
                f"{str(self.path)!r} holds files this campaign cannot use; they are left untouched. "
                f"Move them away and resume again:\n  {listing}"
            )
        return done

    def collect(self, experiments: Mapping[str, ExperimentConfig], fingerprint: str) -> tuple[list[dict], list[dict]]:
        """Records and timings of every finished unit, in the campaign's order."""
        records: list[dict] = []
        timings: list[dict] = []
        for unit in iter_campaign_units(experiments):
            if not (self.path / unit.relpath).is_file():
                continue
            unit_records, timing = self.read_unit(unit, fingerprint)
            records += [{"condition": unit.condition, **r} for r in unit_records]
            timings.append({"condition": unit.condition, **timing})
        return records, timings


def _unit_problem(body: Any, unit: CampaignUnit, fingerprint: str) -> str | None:
    if not isinstance(body, dict) or body.get("format") != UNIT_FORMAT:
        return "is not an inquire-opt unit file"
    if body.get("campaign") != fingerprint:
        return f"belongs to another campaign (fingerprint {body.get('campaign')})"
    if body.get("unit") != asdict(unit):
        return f"holds unit {body.get('unit')}, not {asdict(unit)}"
    records = body.get("records")
    if not isinstance(records, list) or not records or not isinstance(body.get("timing"), dict):
        return "is incomplete"
    missing = [f for f in RECORD_FIELDS if f not in records[0]]
    if missing:
        return f"lacks record fields {missing}"
    return None


# --------------------------------------------------------------------------- worker side
_WORKER: dict[str, tuple] = {}


def _worker_parts(config_json: str):
    """The domain and belief sampler of a configuration, built once per process."""
    parts = _WORKER.get(config_json)
    if parts is None:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        cfg = ExperimentConfig.from_json(json.loads(config_json))
        parts = (cfg, cfg.make_domain(), cfg.make_sampler())
        if len(_WORKER) > 8:
            _WORKER.clear()
        _WORKER[config_json] = parts
    return parts


def _prepare_task_job(config_json: str, task: int) -> TaskData:
    cfg, domain, _ = _worker_parts(config_json)
    return prepare_task(cfg, task, domain)


def _prepare_run_job(config_json: str, task: int, run: int) -> list:
    cfg, domain, _ = _worker_parts(config_json)
    return prepare_run(cfg, task, run, domain)


def _unit_job(config_json: str, unit: CampaignUnit, task: TaskData, samples: list) -> tuple[CampaignUnit, list, dict]:
    cfg, domain, sampler = _worker_parts(config_json)
    records, timing = run_unit(
        cfg, Unit(unit.agent, unit.task, unit.run), domain=domain, task_cache={unit.task: task}, run_samples=samples, sampler=sampler
    )
    return unit, records, timing


# --------------------------------------------------------------------------- the driver
def _config_json(cfg: ExperimentConfig) -> str:
    return json.dumps(cfg.to_json(), sort_keys=True, default=_jsonable)


class _Executor:
    """Runs calls ``f(*args)`` and yields ``(index, result)`` as they complete."""

    def map_unordered(self, calls: Sequence[tuple[Callable, tuple]]) -> Iterator[tuple[int, Any]]:
        for i, (f, args) in enumerate(calls):
            yield i, f(*args)

    def close(self) -> None:
        pass


class _JoblibExecutor(_Executor):
    """joblib's loky worker processes on this machine (one BLAS thread each)."""

    def __init__(self, workers: int) -> None:
        import joblib

        self._parallel = joblib.Parallel(
            n_jobs=workers, backend="loky", return_as="generator_unordered", inner_max_num_threads=1
        )

    def map_unordered(self, calls):
        import joblib

        if calls:
            yield from self._parallel(joblib.delayed(_indexed)(i, f, args) for i, (f, args) in enumerate(calls))


class _RayExecutor(_Executor):
    """Ray tasks (a local instance of ``workers`` CPUs, or the cluster at ``RAY_ADDRESS``).
    Arguments shared by several calls (a run's sample sets) go to the object store once."""

    def __init__(self, workers: int) -> None:
        try:
            import ray
        except ImportError:
            raise ConfigurationError('the ray backend needs Ray: pip install "inquire-opt[ray]" (or pip install ray)') from None
        self.ray = ray
        self._started = False
        if not ray.is_initialized():
            address = os.environ.get("RAY_ADDRESS")
            ray.init(
                address=address,
                num_cpus=None if address else workers,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": {"OPENBLAS_NUM_THREADS": "1"}},
            )
            self._started = True
        self._remote = ray.remote(num_cpus=1)(_indexed)

    def map_unordered(self, calls):
        ray = self.ray
        stored: dict[int, Any] = {}

        def put(x):
            if isinstance(x, (list, TaskData)):  # large and shared: one copy in the object store
                ref = stored.get(id(x))
                if ref is None:
                    ref = stored[id(x)] = ray.put(x)
                return ref
            return x

        pending = [self._remote.remote(i, f, tuple(put(a) for a in args)) for i, (f, args) in enumerate(calls)]
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                yield ray.get(ready[0])
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._started:
            self.ray.shutdown()


def _executor(backend: str, workers: int) -> _Executor:
    if backend not in BACKENDS:
        raise ConfigurationError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "serial":
        return _Executor()
    if backend == "ray":
        return _RayExecutor(workers)
    return _JoblibExecutor(workers)


def _indexed(i: int, f: Callable, args: tuple) -> tuple[int, Any]:
    return i, f(*(_resolve(a) for a in args))


def _resolve(x: Any) -> Any:
    # Ray passes nested object references unresolved: fetch them in the worker
    if type(x).__name__ == "ObjectRef":
        import ray

        return ray.get(x)
    return x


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
    out: "str | os.PathLike",
    *,
    resume: bool = False,
    workers: int = 1,
    backend: str = "local",
    on_progress: Callable[[int, int, str], None] | None = None,
    finish: Callable[[CampaignFolder, list[dict], list[dict]], None] | None = None,
) -> CampaignResult:
    """Run (or resume) ``config`` into the folder ``out``.

    ``workers`` processes (``backend`` "local" or "ray"; "serial" runs in this
    process).  ``on_progress(done, total, what)`` is called after every finished
    unit and prepared input.  ``finish(folder, records, timings)`` writes the
    derived tables and figures once every unit is done.  A Ctrl-C or a dead
    worker stops the campaign with the finished units saved; the exception is
    re-raised after ``campaign.json`` records the status.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigurationError(f"workers must be an integer >= 1, got {workers!r}")
    experiments = config.experiments()
    fingerprint = config.fingerprint()
    folder = CampaignFolder(out)
    if backend not in BACKENDS:
        raise ConfigurationError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    done = folder.start(config, resume=resume)
    all_units = list(iter_campaign_units(experiments))
    todo = [u for u in all_units if u.key not in done]
    jsons = {c: _config_json(cfg) for c, cfg in experiments.items()}

    # what to prepare: tasks (shared by a domain's conditions when they agree) and runs of units still to do
    task_keys = sorted({(u.condition, u.task) for u in todo}, key=lambda k: (list(experiments).index(k[0]), k[1]))
    # a task does not depend on the state condition or the agents: lds_static and lds_changing share theirs
    identity = {c: _config_json(replace(cfg, static_state=False, agents=())) for c, cfg in experiments.items()}
    task_jobs = list(dict.fromkeys((identity[c], t) for c, t in task_keys))
    run_keys = sorted({(u.condition, u.task, u.run) for u in todo}, key=lambda k: (list(experiments).index(k[0]), k[1], k[2]))
    total = len(task_jobs) + len(run_keys) + len(todo)
    count = 0
    started = time.perf_counter()

    def progress(what: str) -> None:
        nonlocal count
        count += 1
        if on_progress is not None:
            on_progress(count, total, what)

    ran = 0
    executor = None
    try:
        executor = _executor(backend, workers)
        prepared: dict[tuple[str, int], TaskData] = {}
        calls = [(_prepare_task_job, (ident, t)) for ident, t in task_jobs]
        for i, data in executor.map_unordered(calls):
            prepared[task_jobs[i]] = data
            progress(f"prepared task {task_jobs[i][1]} of {json.loads(task_jobs[i][0])['domain']}")
        tasks = {(c, t): prepared[(identity[c], t)] for c, t in task_keys}
        runs: dict[tuple[str, int, int], list] = {}
        calls = [(_prepare_run_job, (jsons[c], t, r)) for c, t, r in run_keys]
        for i, data in executor.map_unordered(calls):
            runs[run_keys[i]] = data
            progress(f"sampled run {run_keys[i][2]} of {run_keys[i][0]}")
        remaining = {k: 0 for k in run_keys}
        for u in todo:
            remaining[(u.condition, u.task, u.run)] += 1
        calls = [
            (_unit_job, (jsons[u.condition], u, tasks[(u.condition, u.task)], runs[(u.condition, u.task, u.run)]))
            for u in todo
        ]
        for _, (unit, records, timing) in executor.map_unordered(calls):
            folder.write_unit(fingerprint, unit, records, timing)
            ran += 1
            key = (unit.condition, unit.task, unit.run)
            remaining[key] -= 1
            if remaining[key] == 0:
                runs.pop(key, None)  # free the run's sample sets
            progress(f"{unit.key} {timing['seconds']:.0f}s")
    except KeyboardInterrupt:
        folder.write_meta(config, status="interrupted", finished_units=len(done) + ran, total_units=len(all_units))
        raise
    except Exception as exc:
        folder.write_meta(
            config, status=f"failed: {type(exc).__name__}", finished_units=len(done) + ran, total_units=len(all_units)
        )
        raise
    finally:
        if executor is not None:
            executor.close()
    wall = time.perf_counter() - started
    records, timings = folder.collect(experiments, fingerprint)
    if finish is not None:
        finish(folder, records, timings)
    meta = folder.read_meta()
    wall_total = float(meta.get("wall_seconds", 0.0)) + wall if resume else wall
    folder.write_meta(config, status="finished", wall_seconds=wall_total, total_units=len(all_units))
    return CampaignResult(folder.path, records, timings, wall, ran, "finished")


# --------------------------------------------------------------------------- presets
PAPER_CONDITIONS = (
    Condition("parameter-estimation"),
    Condition("lds", True),
    Condition("lds", False),
    Condition("lander", True),
    Condition("lander", False),
    Condition("pizza", True),
    Condition("pizza", False),
)
def paper_campaign(**overrides: Any) -> CampaignConfig:
    """The paper's evaluation (Section 4, Figs. 1-4): every domain condition, INQUIRE
    unweighted and cost-weighted (20/15/10/5), DemPref (3 demonstrations) and the
    four single-type agents; N = 1000, M = 100, K = 20, 10 runs, 10 test states,
    beta = 20.  Performance is the reference implementation's metric over a fixed
    sample set per test state (``performance="samples"``), which is what Fig. 4
    reports; ``overrides`` replace any shared setting."""
    base = {
        "n_samples": 1000,
        "n_weights": 100,
        "n_queries": 20,
        "runs": 10,
        "tasks": 1,
        "tests": 10,
        "beta": 20.0,
        "seed": 0,
        "performance": "samples",
        "agent_options": {"dempref": {"n_demonstrations": 3}},
    }
    base.update(overrides)
    return CampaignConfig(PAPER_CONDITIONS, PAPER_AGENTS, base, name="paper")


def fast_campaign(**overrides: Any) -> CampaignConfig:
    """The paper campaign's shape (every condition and agent) at a size that runs in
    minutes: N = 40, M = 20, K = 6, 2 runs, 2 test states, and a smaller lander optimiser."""
    base = {
        "n_samples": 40,
        "n_weights": 20,
        "n_queries": 6,
        "runs": 2,
        "tasks": 1,
        "tests": 2,
        "beta": 20.0,
        "seed": 0,
        "performance": "samples",
        "agent_options": {"dempref": {"n_demonstrations": 3}},
    }
    base.update(overrides)
    domain_options = {
        "lander": {"pool_size": 40, "cem_iterations": 1, "cem_population": 8},
        "lds": {"n_starts": 1},
    }
    return CampaignConfig(PAPER_CONDITIONS, PAPER_AGENTS, base, name="paper-fast", domain_options=domain_options)
