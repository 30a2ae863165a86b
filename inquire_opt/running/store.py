"""The results store: run folders (``inquire-opt run``) and campaign folders.

Layout of a run folder::

    .lock           the writer's lock (fcntl.flock) and PID: one writer per folder
    config.json     the resolved configuration and the run's status
    records.csv     one row per (condition, agent, task, run, query): :mod:`inquire_opt.running.records`
    units.csv       one row per finished unit: wall time and teacher statistics
    times.csv       one row per query: the seconds of its selection and its update
    auc.csv         AUC per agent and metric, beside the paper's value
    auc.md          the same as a Markdown table

Every file is written to a temporary name ``.NAME.PID.tmp`` and renamed into
place, so a reader never sees half a file; records are rewritten after every
finished unit, so an interruption loses at most the unit in progress.

A campaign folder (:class:`CampaignFolder`) holds ``campaign.json`` and one
file per finished unit, ``units/CONDITION/AGENT-tT-rR.json``; the tables and
figures beside them are derived from the units and can be rebuilt at any time.
A unit file is verified before use: its unit, its campaign, its records
(query indices exactly 0..K, the unit's own agent/task/run) and the sha256 of
its records' canonical JSON.  A damaged unit is listed and left alone; with
``rerun_damaged`` it is moved aside to ``NAME.damaged`` (never deleted) and rerun.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import asdict
from pathlib import Path
from typing import Any, Mapping, Sequence

from inquire_opt._io import LOCK_NAME, FolderLock, atomic_write_text, csv_text, jsonable, pid_alive, read_csv
from inquire_opt._io import temp_file_parts
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import (
    DEFAULTS_VERSION, FINGERPRINT_SCHEMA,
    CampaignConfig,
    CampaignError,
    CampaignUnit,
    ExperimentConfig,
    iter_campaign_units,
)
from inquire_opt.running.experiment import RECORD_FIELDS
from inquire_opt.running.records import TIME_FIELDS, time_rows, unit_rows

__all__ = [
    "provenance","RunFolder", "CampaignFolder", "UNIT_FORMAT", "CAMPAIGN_RECORD_FIELDS", "records_checksum"]

UNIT_FORMAT = "inquire-opt unit v2"
#: unit files of earlier versions, still read (they carry no checksum)
LEGACY_UNIT_FORMATS = ("inquire-opt unit v1",)
CAMPAIGN_RECORD_FIELDS = ("condition",) + RECORD_FIELDS


def _os_message(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _read_object(path: Path, error: type[Exception], kind: str, note: str = "") -> dict:
    """The JSON object in ``path``; else ``error``: unreadable or corrupt, or not ``kind``."""
    try:
        body = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise error(f"{path} is unreadable or corrupt ({type(exc).__name__}){note}") from None
    if not isinstance(body, dict):
        raise error(f"{path} is not {kind} (a JSON {type(body).__name__}){note}")
    return body


def _create_empty(path: Path, hint: str) -> FolderLock:
    """Create ``path`` (or take it empty) and lock it; refuses a folder with files, before
    and after taking the lock (two processes starting on one folder: one wins)."""
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        what = "is a file" if not path.is_dir() else "exists and is not empty"
        raise ConfigurationError(f"output folder {str(path)!r} {what}; {hint}")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigurationError(f"cannot create output folder {str(path)!r}: {_os_message(exc)}") from None
    lock = FolderLock(path).acquire()
    if any(p.name != LOCK_NAME for p in path.iterdir()):
        lock.release()
        raise ConfigurationError(f"output folder {str(path)!r} exists and is not empty; {hint}")
    return lock


#: distributions whose versions determine the records
_KEY_PACKAGES = ("numpy", "casadi", "cvxpy", "clarabel", "control", "gymnasium", "box2d", "joblib")


def provenance() -> dict:
    """What produced a folder: inquire-opt's version and git commit (when it runs from a
    checkout), Python and the key libraries' versions (read from their metadata, nothing
    imported), the machine's core count and platform."""
    import platform
    import subprocess
    import sys
    from importlib import metadata

    def version(dist: str) -> str | None:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return None

    out = {"inquire_opt": version("inquire-opt"), "python": platform.python_version(),
           "packages": {d: version(d) for d in _KEY_PACKAGES}, "cores": os.cpu_count(),
           "platform": platform.platform(), "executable": sys.executable}
    source = Path(__file__).resolve().parents[2]  # the checkout, when running from one
    try:
        if not (source / ".git").exists():
            return out
        commit = subprocess.run(["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=5)
        if commit.returncode == 0:
            dirty = subprocess.run(["git", "-C", str(source), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=5)
            out["git_commit"] = commit.stdout.strip()
            out["git_dirty"] = bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass  # not a checkout, or no git: the version says what ran
    return out


class RunFolder:
    """A results folder.  ``create`` refuses a folder that already holds files and
    locks the folder until :meth:`close` (or the process ends)."""

    def __init__(self, path: "str | os.PathLike") -> None:
        self.path = Path(path)
        self.lock: FolderLock | None = None

    @classmethod
    def create(cls, path: "str | os.PathLike") -> "RunFolder":
        folder = cls(path)
        folder.lock = _create_empty(folder.path, "choose another --out")
        return folder

    @classmethod
    def open(cls, path: "str | os.PathLike") -> "RunFolder":
        """An existing run folder (``inquire-opt run --resume``), locked until :meth:`close`."""
        folder = cls(path)
        if not (folder.path / "config.json").is_file():
            raise ConfigurationError(f"{str(folder.path)!r} has no config.json: it is not a run folder to resume")
        folder.lock = FolderLock(folder.path).acquire()
        return folder

    def close(self) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    def read_config(self) -> dict:
        """``config.json`` as written by :meth:`write_config`; a corrupt one is a :class:`ConfigurationError`."""
        return _read_object(self.path / "config.json", ConfigurationError, "a run configuration")

    def write_config(self, config: Mapping, status: str) -> None:
        body = {**config, "status": status, "provenance": provenance()}
        atomic_write_text(self.path / "config.json", json.dumps(body, indent=2, default=str) + "\n")

    def write_records(self, records: Sequence[Mapping], fields: Sequence[str]) -> None:
        atomic_write_text(self.path / "records.csv", csv_text(records, fields))

    def write_units(self, units: Sequence[Mapping], earlier_times: Sequence[Mapping] = ()) -> None:
        """``units.csv`` (one row per unit) and ``times.csv`` (one row per query: ``earlier_times``,
        rows read back from a resumed folder, then those of ``units``)."""
        rows = unit_rows(units)
        fields = list(dict.fromkeys(k for u in rows for k in u)) or ["agent", "task", "run", "seconds"]
        atomic_write_text(self.path / "units.csv", csv_text(rows, fields))
        times = [*earlier_times, *time_rows(units)]
        keys = [k for k in ("condition", "agent", "task", "run") if any(k in t for t in times)]
        atomic_write_text(self.path / "times.csv", csv_text(times, [*keys, *TIME_FIELDS]))

    def read_records(self) -> list[dict]:
        return read_csv(self.path / "records.csv")


#: top-level files and folders a campaign writes besides the unit files; all rebuilt from the units
_DERIVED = {"campaign.json", "records.csv", "units.csv", "times.csv", "auc.csv", "auc.md", "figures", "units", LOCK_NAME}
_DAMAGED = re.compile(r"^(?P<name>.+\.json)\.damaged(\.\d+)?$")


def records_checksum(records: Any) -> str:
    """sha256 of the canonical JSON of a unit's records (sorted keys, no spaces)."""
    text = json.dumps(records, sort_keys=True, separators=(",", ":"), default=jsonable)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class CampaignFolder:
    """A campaign's run folder: ``campaign.json``, ``units/``, and the tables and
    figures derived from the units."""

    def __init__(self, path: "str | os.PathLike") -> None:
        self.path = Path(path)
        self.lock: FolderLock | None = None
        self._campaign_id: str | None = None

    # ---- set-up
    def start(self, config: CampaignConfig, *, resume: bool, rerun_damaged: bool = False) -> set[str]:
        """Create the folder (``resume=False``: it must be empty or absent) or check it
        (``resume=True``), and lock it until :meth:`close`; returns the keys of the
        units already finished."""
        if not resume:
            self.lock = _create_empty(self.path, "choose another --out or use --resume")
            self._campaign_id = config.fingerprint()
            try:
                self.write_meta(config, status="running")
            except OSError as exc:
                self.close()
                raise ConfigurationError(f"cannot write in {str(self.path)!r}: {_os_message(exc)}") from None
            return set()
        if not (self.path / "campaign.json").is_file():
            raise CampaignError(f"{str(self.path)!r} has no campaign.json: it is not a campaign folder to resume")
        self.lock = FolderLock(self.path).acquire()
        try:
            saved = self.config()
            if saved.fingerprint() != config.fingerprint():
                raise CampaignError(
                    f"{str(self.path)!r} holds another campaign (fingerprint {saved.fingerprint()} vs "
                    f"{config.fingerprint()}): resume it with its own settings, or choose another --out"
                )
            return self.scan(config, rerun_damaged=rerun_damaged)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    @property
    def campaign_id(self) -> str:
        """The fingerprint the unit files carry: the one in ``campaign.json`` (a folder of an
        earlier fingerprint schema keeps its own)."""
        if self._campaign_id is None:
            meta = self.read_meta()
            fp = meta.get("fingerprint")
            self._campaign_id = fp if isinstance(fp, str) and fp else self.config().fingerprint()
        return self._campaign_id

    def write_meta(self, config: CampaignConfig, status: str, **extra: Any) -> None:
        exists = (self.path / "campaign.json").is_file()
        cid = self.campaign_id if exists else config.fingerprint()
        self._campaign_id = cid
        schema = FINGERPRINT_SCHEMA if cid == config.fingerprint() else 1
        defaults = self.read_meta().get("defaults_version", 1) if exists else DEFAULTS_VERSION  # the first write's
        body = {**config.to_json(), "fingerprint": cid, "fingerprint_schema": schema, "defaults_version": defaults,
                "status": status, **extra, "provenance": provenance()}
        atomic_write_text(self.path / "campaign.json", json.dumps(body, indent=2, default=jsonable) + "\n")

    def read_meta(self) -> dict:
        path = self.path / "campaign.json"
        if not path.is_file():
            raise CampaignError(f"{str(self.path)!r} has no campaign.json: it is not a campaign folder")
        return _read_object(path, CampaignError, "a campaign description", "; not touching it")

    def config(self) -> CampaignConfig:
        try:
            return CampaignConfig.from_json(self.read_meta())
        except CampaignError as exc:
            raise CampaignError(f"{self.path / 'campaign.json'}: {exc}") from None

    # ---- units
    def write_unit(self, config_fingerprint: str, unit: CampaignUnit, records: list[dict], timing: dict) -> None:
        records = json.loads(json.dumps(records, default=jsonable))  # as read back: the checksum's input
        body = {
            "format": UNIT_FORMAT,
            "campaign": config_fingerprint,
            "unit": asdict(unit),
            "checksum": records_checksum(records),
            "records": records,
            "timing": timing,
        }
        atomic_write_text(self.path / unit.relpath, json.dumps(body, default=jsonable) + "\n")

    def check_unit(self, unit: CampaignUnit, n_queries: int, fingerprint: str | None = None) -> tuple[Any, str | None]:
        """``(body, problem)`` of the unit's file; ``problem`` is None for a sound unit."""
        path = self.path / unit.relpath
        try:
            body = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            return None, f"corrupt ({type(exc).__name__})"
        return body, _unit_problem(body, unit, fingerprint or self.campaign_id, n_queries)

    def read_unit(self, unit: CampaignUnit, fingerprint: str | None = None, n_queries: int | None = None):
        """``(records, timing)`` of a verified unit file, else a :class:`CampaignError`."""
        if n_queries is None:
            n_queries = self.config().experiments()[unit.condition].n_queries
        body, problem = self.check_unit(unit, n_queries, fingerprint)
        if problem:
            raise CampaignError(
                f"{self.path / unit.relpath} is damaged: {problem}; it is left untouched. "
                f"Rerun it with: inquire-opt reproduce --resume {self.path} --rerun-damaged"
            )
        return body["records"], body["timing"]

    def scan(self, config: CampaignConfig, *, rerun_damaged: bool = False) -> set[str]:
        """Check every file under the folder; return the finished units' keys.
        Raises :class:`CampaignError` listing every damaged or foreign file; with
        ``rerun_damaged``, damaged units (and only they) are moved aside to ``NAME.damaged``."""
        experiments = config.experiments()
        expected = {u.relpath: u for u in iter_campaign_units(experiments)}
        problems: list[str] = []
        damaged: list[tuple[Path, str]] = []
        done: set[str] = set()
        for path in sorted(self.path.rglob("*")):
            rel = path.relative_to(self.path).as_posix()
            top = rel.split("/", 1)[0]
            if path.is_dir():
                if top not in _DERIVED or (top == "units" and rel.count("/") == 1 and path.name not in experiments):
                    problems.append(f"{rel}/: a folder this campaign does not write")
                continue
            parts = temp_file_parts(path.name)
            if parts is not None and self._writes(path.parent / parts[0], expected):
                if not pid_alive(parts[1]):
                    path.unlink()  # an interrupted write of ours: the unit it belonged to is rerun
                continue  # a live writer's file is never touched
            if top != "units":
                if top not in _DERIVED:
                    problems.append(f"{rel}: a file this campaign does not write")
                continue
            m = _DAMAGED.match(path.name)
            if m and path.with_name(m.group("name")).relative_to(self.path).as_posix() in expected:
                continue  # a unit moved aside earlier: kept for the record
            unit = expected.get(rel)
            if unit is None:
                problems.append(f"{rel}: not a unit of this campaign")
                continue
            _, problem = self.check_unit(unit, experiments[unit.condition].n_queries)
            if problem:
                damaged.append((path, problem))
                continue
            done.add(unit.key)
        if problems or (damaged and not rerun_damaged):
            listing = "\n  ".join(problems + [f"{p.relative_to(self.path).as_posix()}: {why}" for p, why in damaged])
            hint = "Move them away and resume again"
            if damaged and not problems:
                hint = f"Rerun the damaged units (moved aside to NAME.damaged) with --rerun-damaged: " \
                       f"inquire-opt reproduce --resume {self.path} --rerun-damaged"
            raise CampaignError(
                f"{str(self.path)!r} holds files this campaign cannot use; they are left untouched. {hint}:\n  {listing}"
            )
        for path, _ in damaged:
            aside, n = path.with_name(path.name + ".damaged"), 0
            while aside.exists():
                n += 1
                aside = path.with_name(f"{path.name}.damaged.{n}")
            os.rename(path, aside)
        return done

    def _writes(self, target: Path, expected: Mapping[str, CampaignUnit]) -> bool:
        """Whether this campaign writes a file at ``target`` (so ``.NAME.PID.tmp`` beside it is ours)."""
        rel = target.relative_to(self.path).as_posix()
        return rel in expected or (rel in _DERIVED and rel != LOCK_NAME) or rel.startswith("figures/")

    def collect(self, experiments: Mapping[str, ExperimentConfig], fingerprint: str | None = None) -> tuple[list[dict], list[dict]]:
        """Records and timings of every finished unit, in the campaign's order; the
        unit's own condition, agent, task and run are authoritative."""
        records: list[dict] = []
        timings: list[dict] = []
        for unit in iter_campaign_units(experiments):
            if not (self.path / unit.relpath).is_file():
                continue
            unit_records, timing = self.read_unit(unit, fingerprint, experiments[unit.condition].n_queries)
            own = {"condition": unit.condition, "agent": unit.agent, "task": unit.task, "run": unit.run}
            records += [{"condition": unit.condition, **r, **own} for r in unit_records]
            timings.append({"condition": unit.condition, **timing, **own})
        return records, timings


def _unit_problem(body: Any, unit: CampaignUnit, fingerprint: str, n_queries: int) -> str | None:
    if not isinstance(body, dict) or body.get("format") not in (UNIT_FORMAT, *LEGACY_UNIT_FORMATS):
        return "is not an inquire-opt unit file"
    if body.get("campaign") != fingerprint:
        return f"belongs to another campaign (fingerprint {body.get('campaign')})"
    if body.get("unit") != asdict(unit):
        return f"holds unit {body.get('unit')}, not {asdict(unit)}"
    records = body.get("records")
    if not isinstance(records, list) or not records or not isinstance(body.get("timing"), dict):
        return "is incomplete"
    if not all(isinstance(r, dict) for r in records):
        return "holds records that are not JSON objects"
    missing = sorted({f for r in records for f in RECORD_FIELDS if f not in r})
    if missing:
        return f"lacks record fields {missing}"
    if [r["query"] for r in records] != list(range(n_queries + 1)):
        return f"is incomplete: query indices {[r['query'] for r in records]}, expected 0..{n_queries}"
    own = {"condition": unit.condition, "agent": unit.agent, "task": unit.task, "run": unit.run}
    for r in records:
        wrong = {k: r[k] for k, v in own.items() if k in r and r[k] != v}
        if wrong:
            return f"holds a record of another unit ({wrong})"
    if body["format"] == UNIT_FORMAT and body.get("checksum") != records_checksum(records):
        return "fails its checksum (its records were changed after they were written)"
    return None
