"""A campaign's folder: ``campaign.json``, one verified file per finished unit, and the
tables and figures derived from them.

Layout: ``campaign.json`` (the campaign, its fingerprint, the seal of its settings and its
status) and one file per finished unit, ``units/CONDITION/AGENT-tT-rR.json``; the tables
and figures beside them are derived from the units and can be rebuilt at any time.

``campaign.json`` is verified before use (:meth:`CampaignFolder.verified_config`): its
settings must still give the seal written with them (``settings_keys``,
``settings_fingerprint``: :mod:`inquire_opt.running.integrity`; the refusal names every
changed setting), and, for a folder of today's fingerprint schema, the fingerprint its
units carry; the plugin modules it names are imported only when the user names them.
A unit file is verified before use (:mod:`inquire_opt.running.unit_file`): its unit, its
campaign, its records (query indices exactly 0..K, the unit's own agent/task/run, possible
distances and costs) and the sha256 of its records' canonical JSON.  A damaged unit is
listed and left alone; with ``rerun_damaged`` it is moved aside to ``NAME.damaged`` (never
deleted) and rerun.
A folder of an earlier schema (no seal; fingerprint schema 1) is read as before and
sealed at its next write.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from inquire_opt._io import LOCK_NAME, FolderLock, atomic_write_text, jsonable, pid_alive, temp_file_parts
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import condition_name
from inquire_opt.running.config import (
    DEFAULTS_VERSION,
    FINGERPRINT_SCHEMA,
    CampaignConfig,
    CampaignError,
    CampaignUnit,
    ExperimentConfig,
    iter_campaign_units,
)
from inquire_opt.running.integrity import (
    check_folder_imports,
    check_sealed,
    create_empty,
    os_message,
    provenance,
    read_object,
    seal,
)
from inquire_opt.running.records import RECORD_FIELDS
from inquire_opt.running.unit_file import LEGACY_UNIT_FORMATS, UNIT_FORMAT, records_checksum, unit_body, unit_problem

__all__ = [
    "CampaignFolder",
    "UNIT_FORMAT",
    "LEGACY_UNIT_FORMATS",
    "CAMPAIGN_RECORD_FIELDS",
    "records_checksum",
    "campaign_settings",
]

CAMPAIGN_RECORD_FIELDS = ("condition",) + RECORD_FIELDS


def campaign_settings(description: Mapping[str, Any]) -> dict[str, Any]:
    """What decides a campaign's records, one entry per setting (``base.seed``,
    ``domain_options.lds``, ``conditions``, ``agents``): the input of its seal."""
    conditions = description.get("conditions")
    if isinstance(conditions, list) and all(
        isinstance(c, Mapping) and isinstance(c.get("domain"), str) for c in conditions
    ):  # by name: lds_static, parameter_estimation
        conditions = [condition_name(c["domain"], bool(c.get("static_state", False))) for c in conditions]
    out = {"conditions": conditions, "agents": description.get("agents")}
    for part in ("base", "domain_options"):
        value = description.get(part) or {}
        if isinstance(value, Mapping):
            out.update({f"{part}.{k}": v for k, v in value.items()})
        else:
            out[part] = value
    return out


def _imports_of(description: Mapping[str, Any]) -> list[dict]:
    """The settings whose names a campaign description would import (its base, with its agents and
    its conditions' domains as names)."""
    base, conditions = description.get("base"), description.get("conditions")
    agents, options = description.get("agents"), description.get("domain_options")
    domains = [c.get("domain") for c in conditions if isinstance(c, Mapping)] if isinstance(conditions, list) else []
    return [
        dict(base) if isinstance(base, Mapping) else {},
        {
            "agents": agents if isinstance(agents, list) else [],
            "domain_options": dict(options) if isinstance(options, Mapping) else {},
        },
        *({"domain": d} for d in domains),
    ]


#: top-level files and folders a campaign writes besides the unit files; all rebuilt from the units
_DERIVED = {
    "campaign.json",
    "records.csv",
    "units.csv",
    "times.csv",
    "auc.csv",
    "auc.md",
    "figures",
    "units",
    LOCK_NAME,
}
_DAMAGED = re.compile(r"^(?P<name>.+\.json)\.damaged(\.\d+)?$")


class CampaignFolder:
    """A campaign's run folder: ``campaign.json``, ``units/``, and the tables and
    figures derived from the units."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.lock: FolderLock | None = None
        self._campaign_id: str | None = None

    # ---- set-up
    def start(self, config: CampaignConfig, *, resume: bool, rerun_damaged: bool = False) -> set[str]:
        """Create the folder (``resume=False``: it must be empty or absent) or check it
        (``resume=True``), and lock it until :meth:`close`; returns the keys of the
        units already finished."""
        if not resume:
            self.lock = create_empty(self.path, "choose another --out or use --resume")
            self._campaign_id = config.fingerprint()
            try:
                self.write_meta(config, status="running")
            except OSError as exc:
                self.close()
                raise ConfigurationError(f"cannot write in {str(self.path)!r}: {os_message(exc)}") from None
            return set()
        if not (self.path / "campaign.json").is_file():
            raise CampaignError(f"{str(self.path)!r} has no campaign.json: it is not a campaign folder to resume")
        self.lock = FolderLock(self.path).acquire()
        try:
            own = list(config.base.get("plugins") or ())  # the caller's campaign imported these
            saved = self.verified_config(plugins=own)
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
        description = config.to_json()
        sealed = seal(campaign_settings(description))
        body = {
            **description,
            "fingerprint": cid,
            "fingerprint_schema": schema,
            "defaults_version": defaults,
            "settings_fingerprint": sealed["fingerprint"],
            "settings_keys": sealed["fingerprint_keys"],
            "status": status,
            **extra,
            "provenance": provenance(),
        }
        atomic_write_text(self.path / "campaign.json", json.dumps(body, indent=2, default=jsonable) + "\n")

    def read_meta(self) -> dict:
        path = self.path / "campaign.json"
        if not path.is_file():
            raise CampaignError(f"{str(self.path)!r} has no campaign.json: it is not a campaign folder")
        return read_object(path, CampaignError, "a campaign description", "; not touching it")

    def config(self, *, plugins: Collection[str] | None = ()) -> CampaignConfig:
        """The campaign of ``campaign.json``; a description naming a module to import beyond
        ``plugins`` (the user's ``--plugin`` modules; ``None`` trusts the folder) is refused."""
        meta = self.read_meta()
        check_folder_imports(_imports_of(meta), plugins, str(self.path / "campaign.json"))
        try:
            return CampaignConfig.from_json(meta)
        except CampaignError as exc:
            raise CampaignError(f"{self.path / 'campaign.json'}: {exc}") from None

    def verified_config(self, *, plugins: Collection[str] | None = ()) -> CampaignConfig:
        """:meth:`config`, verified: its settings still give the seal written with them (the
        refusal names the changed settings) and, in a folder of today's fingerprint schema,
        the fingerprint its units carry."""
        config = self.config(plugins=plugins)
        meta = self.read_meta()
        where = str(self.path / "campaign.json")
        if "settings_keys" in meta or "settings_fingerprint" in meta:
            check_sealed(
                campaign_settings(meta),
                meta.get("settings_keys"),
                meta.get("settings_fingerprint"),
                where,
                CampaignError,
            )
        stored = meta.get("fingerprint")
        if meta.get("fingerprint_schema") == FINGERPRINT_SCHEMA and isinstance(stored, str) and stored:
            try:
                now = config.fingerprint()
            except ConfigurationError as exc:
                raise CampaignError(f"{where}: {exc}") from None
            if now != stored:
                raise CampaignError(
                    f"{where} was changed after it was written: its settings give fingerprint {now}, not the "
                    f"{stored} its units carry; restore them, or start a new folder"
                )
        return config

    # ---- units
    def write_unit(self, config_fingerprint: str, unit: CampaignUnit, records: list[dict], timing: dict) -> None:
        body = unit_body(config_fingerprint, unit, records, timing)
        atomic_write_text(self.path / unit.relpath, json.dumps(body, default=jsonable) + "\n")

    def check_unit(self, unit: CampaignUnit, n_queries: int, fingerprint: str | None = None) -> tuple[Any, str | None]:
        """``(body, problem)`` of the unit's file; ``problem`` is None for a sound unit."""
        path = self.path / unit.relpath
        try:
            body = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            return None, f"corrupt ({type(exc).__name__})"
        return body, unit_problem(body, unit, fingerprint or self.campaign_id, n_queries)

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
                hint = (
                    f"Rerun the damaged units (moved aside to NAME.damaged) with --rerun-damaged: "
                    f"inquire-opt reproduce --resume {self.path} --rerun-damaged"
                )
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

    def collect(
        self, experiments: Mapping[str, ExperimentConfig], fingerprint: str | None = None
    ) -> tuple[list[dict], list[dict]]:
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
