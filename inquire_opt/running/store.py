"""The results store: run folders (``inquire-opt run``) and campaign folders.

Layout of a run folder::

    config.json     the resolved configuration and the run's status
    records.csv     one row per (agent, task, run, query index), columns RECORD_FIELDS
    units.csv       one row per finished unit: wall time and teacher statistics
    auc.csv         AUC per agent and metric, beside the paper's value
    auc.md          the same as a Markdown table

Every file is written to a temporary name and renamed into place, so a reader
never sees half a file; records are rewritten after every finished unit, so an
interruption loses at most the unit in progress.

A campaign folder (:class:`CampaignFolder`) holds ``campaign.json`` and one
file per finished unit, ``units/CONDITION/AGENT-tT-rR.json``, written under a
temporary name and renamed into place; the tables and figures beside them are
derived from the units and can be rebuilt at any time.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import asdict
from pathlib import Path
from typing import Any, Mapping, Sequence

from inquire_opt._io import atomic_write_text, csv_text, jsonable, read_csv
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import (
    CampaignConfig,
    CampaignError,
    CampaignUnit,
    ExperimentConfig,
    iter_campaign_units,
)
from inquire_opt.running.experiment import RECORD_FIELDS

__all__ = ["RunFolder", "CampaignFolder", "UNIT_FORMAT", "CAMPAIGN_RECORD_FIELDS"]

UNIT_FORMAT = "inquire-opt unit v1"
CAMPAIGN_RECORD_FIELDS = ("condition",) + RECORD_FIELDS


class RunFolder:
    """A results folder.  ``create`` refuses a folder that already holds files."""

    def __init__(self, path: "str | os.PathLike") -> None:
        self.path = Path(path)

    @classmethod
    def create(cls, path: "str | os.PathLike") -> "RunFolder":
        p = Path(path)
        if p.exists() and (not p.is_dir() or any(p.iterdir())):
            raise ConfigurationError(f"output folder {str(p)!r} exists and is not empty; choose another --out")
        p.mkdir(parents=True, exist_ok=True)
        return cls(p)

    def write_config(self, config: Mapping, status: str) -> None:
        atomic_write_text(self.path / "config.json", json.dumps({**config, "status": status}, indent=2, default=str) + "\n")

    def write_records(self, records: Sequence[Mapping], fields: Sequence[str]) -> None:
        atomic_write_text(self.path / "records.csv", csv_text(records, fields))

    def write_units(self, units: Sequence[Mapping]) -> None:
        fields = list(dict.fromkeys(k for u in units for k in u)) or ["agent", "task", "run", "seconds"]
        atomic_write_text(self.path / "units.csv", csv_text(units, fields))


    def read_records(self) -> list[dict]:
        return read_csv(self.path / "records.csv")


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
        atomic_write_text(self.path / "campaign.json", json.dumps(body, indent=2, default=jsonable) + "\n")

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
        atomic_write_text(self.path / unit.relpath, json.dumps(body, default=jsonable) + "\n")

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
