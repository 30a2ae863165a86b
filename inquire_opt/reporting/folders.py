"""Reading results folders back: the records that :mod:`inquire_opt.reporting.report` draws.

- :func:`load_records`: the records, unit timings and K of a campaign folder (its
  unit files, or its ``records.csv`` when published without them) or of an
  ``inquire-opt run`` folder (``records.csv`` and ``config.json``), so
  ``inquire-opt report FOLDER`` redraws everything without rerunning anything;
- :func:`published_units` and :func:`rerun_unit`: a published campaign's records
  by unit, and one unit computed afresh, to check the code still gives them.
"""

from __future__ import annotations

import os
from pathlib import Path

from inquire_opt._io import read_csv
from inquire_opt._validate import positive_int
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import Condition
from inquire_opt.running.experiment import Unit, run_unit
from inquire_opt.running.store import CampaignFolder, RunFolder

__all__ = ["load_records", "load_configs", "published_units", "rerun_unit"]


def load_configs(folder: "str | os.PathLike") -> dict[str, dict]:
    """condition -> the resolved settings (``ExperimentConfig.to_json()`` of a campaign's
    condition, or a run folder's ``config.json``) of a campaign or run folder; the tables
    read N and M from them.  A malformed folder is a :class:`ConfigurationError`."""
    path = Path(folder)
    if (path / "campaign.json").is_file():
        try:
            experiments = CampaignFolder(path).config().experiments()
        except ConfigurationError as exc:
            raise ConfigurationError(f"{path / 'campaign.json'}: {exc}") from None
        return {c: cfg.to_json() for c, cfg in experiments.items()}
    if (path / "config.json").is_file():
        config = _run_config(path / "config.json")
        return {Condition(config["domain"], config.get("static_state", False)).name: config}
    raise ConfigurationError(f"{str(path)!r} has neither campaign.json nor config.json")


def load_records(folder: "str | os.PathLike") -> tuple[list[dict], list[dict], int | None]:
    """(records, timings, K) of a campaign folder (from its unit files, each verified; from
    its ``records.csv`` when the unit files were left out, as in published results)
    or of an ``inquire-opt run`` folder.  A malformed folder is a :class:`ConfigurationError`
    (or :class:`CampaignError`) naming the file."""
    path = Path(folder)
    if (path / "campaign.json").is_file() and not (path / "units").is_dir() and (path / "records.csv").is_file():
        # a campaign's published results: its tables without the unit files
        config = CampaignFolder(path).config()
        records = read_csv(path / "records.csv")
        timings = read_csv(path / "units.csv") if (path / "units.csv").is_file() else []
        k = positive_int(f"n_queries of {path / 'campaign.json'}", config.base.get("n_queries", 20))
        return _nonempty(records, path / "records.csv"), timings, k
    if (path / "campaign.json").is_file():
        cf = CampaignFolder(path)
        config = cf.config()
        try:
            experiments = config.experiments()
        except ConfigurationError as exc:
            raise ConfigurationError(f"{path / 'campaign.json'}: {exc}") from None
        records, timings = cf.collect(experiments)
        k = next(iter(experiments.values())).n_queries
        if not records:
            raise ConfigurationError(f"{str(path)!r} has no finished units yet")
        return records, timings, k
    if (path / "config.json").is_file() and (path / "records.csv").is_file():
        config = _run_config(path / "config.json")
        condition = Condition(config["domain"], config.get("static_state", False)).name
        records = [{"condition": condition, **r} for r in read_csv(path / "records.csv")]
        timings = []
        if (path / "units.csv").is_file():
            timings = [{"condition": condition, **r} for r in read_csv(path / "units.csv")]
        return _nonempty(records, path / "records.csv"), timings, config.get("n_queries", 20)
    raise ConfigurationError(
        f"{str(path)!r} is neither a campaign folder (campaign.json) nor a run folder (config.json and records.csv)"
    )


def _run_config(path: Path) -> dict:
    """A run folder's ``config.json``, checked for what a report reads from it."""
    config = RunFolder(path.parent).read_config()
    if not isinstance(config.get("domain"), str):
        raise ConfigurationError(f"{path} names no domain (\"domain\": {config.get('domain')!r})")
    if not isinstance(config.get("static_state", False), bool):
        raise ConfigurationError(f"{path}: static_state must be true or false, got {config['static_state']!r}")
    positive_int(f"n_queries of {path}", config.get("n_queries", 20))
    return config


def _nonempty(records: list[dict], path: Path) -> list[dict]:
    if not records:
        raise ConfigurationError(f"{path} holds no records")
    return records


def published_units(folder: "str | os.PathLike") -> dict[tuple[str, str, int, int], list[dict]]:
    """(condition, agent, task, run) -> that unit's records (strings, by query index) in a
    campaign folder's ``records.csv``."""
    units: dict[tuple[str, str, int, int], list[dict]] = {}
    for row in read_csv(Path(folder) / "records.csv"):
        units.setdefault((row["condition"], row["agent"], int(row["task"]), int(row["run"])), []).append(row)
    for rows in units.values():
        rows.sort(key=lambda r: int(r["query"]))
    return units


def rerun_unit(folder: "str | os.PathLike", condition: str, agent: str, task: int, run: int) -> list[dict]:
    """The records of one unit of the campaign in ``folder`` (its ``campaign.json``),
    computed afresh: a check that the code still gives the published records."""
    experiments = CampaignFolder(folder).config().experiments()
    if condition not in experiments:
        raise ConfigurationError(f"{condition!r} is not a condition of {folder}; it has {sorted(experiments)}")
    records, _ = run_unit(experiments[condition], Unit(agent, task, run))
    return records
