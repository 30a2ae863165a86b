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
from collections.abc import Collection
from pathlib import Path

from inquire_opt._io import read_csv
from inquire_opt._validate import positive_int
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import Condition
from inquire_opt.running.experiment import Unit, run_unit
from inquire_opt.running.store import CampaignFolder, RunFolder

__all__ = ["load_records", "load_configs", "published_units", "rerun_unit"]


def load_configs(folder: str | os.PathLike, *, plugins: Collection[str] | None = ()) -> dict[str, dict]:
    """condition -> the resolved settings (``ExperimentConfig.to_json()`` of a campaign's
    condition, or a run folder's ``config.json``) of a campaign or run folder; the tables
    read N and M from them.  A malformed folder is a :class:`ConfigurationError`; a folder
    naming plugin modules beyond ``plugins`` (``None``: trust it) is refused."""
    path = Path(folder)
    if (path / "campaign.json").is_file():
        try:
            experiments = CampaignFolder(path).verified_config(plugins=plugins).experiments()
        except ConfigurationError as exc:
            raise ConfigurationError(f"{path / 'campaign.json'}: {exc}") from None
        return {c: cfg.to_json() for c, cfg in experiments.items()}
    if (path / "config.json").is_file():
        config = _run_config(path / "config.json", plugins)
        return {Condition(config["domain"], config.get("static_state", False)).name: config}
    raise ConfigurationError(f"{str(path)!r} has neither campaign.json nor config.json")


def load_records(
    folder: str | os.PathLike, *, plugins: Collection[str] | None = ()
) -> tuple[list[dict], list[dict], int | None]:
    """(records, timings, K) of a campaign folder (from its unit files, each verified; from
    its ``records.csv`` when the unit files were left out, as in published results)
    or of an ``inquire-opt run`` folder (its finished units, verified:
    :meth:`~inquire_opt.running.store.RunFolder.verify`).  A malformed folder is a
    :class:`ConfigurationError` (or :class:`CampaignError`) naming the file; ``plugins`` as
    for :func:`load_configs`."""
    path = Path(folder)
    if (path / "campaign.json").is_file() and not (path / "units").is_dir() and (path / "records.csv").is_file():
        # a campaign's published results: its tables without the unit files
        config = CampaignFolder(path).verified_config(plugins=plugins)
        records = read_csv(path / "records.csv")
        timings = read_csv(path / "units.csv") if (path / "units.csv").is_file() else []
        k = positive_int(f"n_queries of {path / 'campaign.json'}", config.base.get("n_queries", 20))
        return _nonempty(records, path / "records.csv"), timings, k
    if (path / "campaign.json").is_file():
        cf = CampaignFolder(path)
        config = cf.verified_config(plugins=plugins)
        try:
            experiments = config.experiments()
        except ConfigurationError as exc:
            raise ConfigurationError(f"{path / 'campaign.json'}: {exc}") from None
        records, timings = cf.collect(experiments)
        k = next(iter(experiments.values())).n_queries
        if not records:
            raise ConfigurationError(f"{str(path)!r} has no finished units yet")
        return records, timings, k
    if (path / "config.json").is_file() and (path / "records.csv").exists():
        settings = _run_config(path / "config.json", plugins)
        condition = Condition(settings["domain"], settings.get("static_state", False)).name
        run = RunFolder(path)
        if (path / "units.csv").exists():  # the finished units, verified
            state = run.verify(settings, exact=False)
            rows, timings = state.records, state.timings
        else:  # a folder without units.csv (made by hand): its records as they are
            rows, timings = run.read_records(), []
        records = [{"condition": condition, **r} for r in rows]
        timings = [{"condition": condition, **t} for t in timings]
        return _nonempty(records, path / "records.csv"), timings, settings.get("n_queries", 20)
    raise ConfigurationError(
        f"{str(path)!r} is neither a campaign folder (campaign.json) nor a run folder (config.json and records.csv)"
    )


def _run_config(path: Path, plugins: Collection[str] | None = ()) -> dict:
    """A run folder's settings (``config.json`` without its status), verified
    (:meth:`~inquire_opt.running.store.RunFolder.settings`) and checked for what a report reads from it."""
    config = RunFolder(path.parent).settings(plugins=plugins)
    if not isinstance(config.get("domain"), str):
        raise ConfigurationError(f'{path} names no domain ("domain": {config.get("domain")!r})')
    if not isinstance(config.get("static_state", False), bool):
        raise ConfigurationError(f"{path}: static_state must be true or false, got {config['static_state']!r}")
    positive_int(f"n_queries of {path}", config.get("n_queries", 20))
    return config


def _nonempty(records: list[dict], path: Path) -> list[dict]:
    if not records:
        raise ConfigurationError(f"{path} holds no records")
    return records


def published_units(folder: str | os.PathLike) -> dict[tuple[str, str, int, int], list[dict]]:
    """(condition, agent, task, run) -> that unit's records (strings, by query index) in a
    campaign folder's ``records.csv``."""
    units: dict[tuple[str, str, int, int], list[dict]] = {}
    for row in read_csv(Path(folder) / "records.csv"):
        units.setdefault((row["condition"], row["agent"], int(row["task"]), int(row["run"])), []).append(row)
    for rows in units.values():
        rows.sort(key=lambda r: int(r["query"]))
    return units


def rerun_unit(folder: str | os.PathLike, condition: str, agent: str, task: int, run: int) -> list[dict]:
    """The records of one unit of the campaign in ``folder`` (its ``campaign.json``),
    computed afresh: a check that the code still gives the published records."""
    experiments = CampaignFolder(folder).config().experiments()
    if condition not in experiments:
        raise ConfigurationError(f"{condition!r} is not a condition of {folder}; it has {sorted(experiments)}")
    records, _ = run_unit(experiments[condition], Unit(agent, task, run))
    return records
