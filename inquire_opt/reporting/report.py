"""Tables and figures of a campaign (or of one ``inquire-opt run`` folder), from saved records.

:func:`write_report` writes, into a run folder:

    records.csv     every per-query record, with its condition (columnar, one row per query)
    units.csv       wall time and teacher/domain statistics per unit
    auc.csv         condition, agent, metric, value, paper: the AUC of every curve beside Fig. 4
    auc.md          the same as Markdown: one table per metric, a column per condition,
                    each cell "ours (paper)"
    figures/        distance.png, performance.png, cost.png (Figs. 2-3), interaction_types.png (Fig. 1)

:func:`load_records` reads the records back from a campaign folder (its unit
files) or a ``run`` folder (``records.csv`` and ``config.json``), so
``inquire-opt report FOLDER`` redraws everything without rerunning anything.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Mapping, Sequence

from inquire_opt._io import atomic_write_text, csv_text, read_csv
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_AGENTS, PAPER_COLUMNS, paper_value
from inquire_opt.reporting.curves import auc_table

__all__ = [
    "auc_by_condition",
    "auc_rows",
    "format_auc_markdown",
    "write_report",
    "load_records",
    "published_units",
    "rerun_unit",
]

METRICS = ("distance", "performance", "cost")
_CONDITION_ORDER = PAPER_COLUMNS + ("pizza_static", "pizza_changing")
_AGENT_ORDER = PAPER_AGENTS


def _order(names, preferred: Sequence[str]) -> list[str]:
    names = list(dict.fromkeys(names))
    return [n for n in preferred if n in names] + sorted(n for n in names if n not in preferred)


def auc_by_condition(records: Sequence[Mapping]) -> dict[str, dict[str, dict[str, float]]]:
    """condition -> agent -> metric -> AUC (see :func:`evaluation.auc_table`)."""
    if not records:
        raise ConfigurationError("no records to summarise")
    by_condition: dict[str, list[Mapping]] = {}
    for r in records:
        by_condition.setdefault(str(r["condition"]), []).append(r)
    return {c: auc_table(by_condition[c]) for c in _order(by_condition, _CONDITION_ORDER)}


def _paper(metric: str, agent: str, condition: str) -> float | None:
    return paper_value(metric, agent, condition if condition in PAPER_COLUMNS else None)


def _our_mean(tables, metric: str, agent: str) -> float | None:
    """Our mean over the paper's columns, over the same cells the paper averages
    (every paper column it has a value for); None unless all of them are present."""
    cells = [c for c in PAPER_COLUMNS if _paper(metric, agent, c) is not None]
    if not cells or any(metric not in tables.get(c, {}).get(agent, {}) for c in cells):
        return None
    return sum(tables[c][agent][metric] for c in cells) / len(cells)


def auc_rows(tables: Mapping[str, Mapping[str, Mapping[str, float]]]) -> list[dict]:
    """Long rows: condition, agent, metric, value, paper (the mean rows use condition "mean")."""
    rows = []
    agents = _order((a for t in tables.values() for a in t), _AGENT_ORDER)
    for metric in METRICS:
        for agent in agents:
            for cond, table in tables.items():
                if agent in table:
                    rows.append(
                        {"condition": cond, "agent": agent, "metric": metric, "value": table[agent].get(metric),
                         "paper": _paper(metric, agent, cond)}
                    )
            mean = _our_mean(tables, metric, agent)
            if mean is not None:
                rows.append({"condition": "mean", "agent": agent, "metric": metric, "value": mean,
                             "paper": paper_value(metric, agent, "mean")})
    return rows


def format_auc_markdown(tables: Mapping[str, Mapping[str, Mapping[str, float]]], *, n_queries: int | None = None) -> str:
    """One Markdown table per metric: a row per agent, a column per condition (and
    the mean over the paper's columns when all are present), cells "ours (paper)"."""
    conditions = list(tables)
    agents = _order((a for t in tables.values() for a in t), _AGENT_ORDER)
    show_mean = all(c in tables for c in PAPER_COLUMNS)

    def cell(value, paper) -> str:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return ""
        return f"{value:.2f}" + (f" ({paper:.2f})" if paper is not None else "")

    out = []
    better = {"distance": "lower is better", "performance": "higher is better", "cost": "lower is better"}
    for metric in METRICS:
        out.append(f"**{metric} AUC** ({better[metric]}; the paper's Fig. 4 value in parentheses)")
        out.append("")
        head = ["agent"] + conditions + (["mean"] if show_mean else [])
        out.append("| " + " | ".join(head) + " |")
        out.append("|---|" + "---:|" * (len(head) - 1))
        for agent in agents:
            cells = [cell(tables[c].get(agent, {}).get(metric), _paper(metric, agent, c)) for c in conditions]
            if show_mean:
                cells.append(cell(_our_mean(tables, metric, agent), paper_value(metric, agent, "mean")))
            out.append(f"| {agent} | " + " | ".join(cells) + " |")
        out.append("")
    out.append(
        "AUC: the mean curve summed over query indices 0..K; cost: distance summed over cumulative costs 0..200. "
        "The paper's INQUIRE cost value is its cost-weighted condition, shown on inquire-weighted."
    )
    if n_queries is not None and n_queries != 20:
        out.append(f"These runs have K = {n_queries} queries, the paper's 20: the sums compare in shape only.")
    return "\n".join(out) + "\n"


def write_report(folder: "str | os.PathLike", records: Sequence[Mapping], timings: Sequence[Mapping] = (), *,
                 n_queries: int | None = None, figures: bool = True) -> dict:
    """Write the tables and figures of ``records`` into ``folder``; returns
    ``{"tables": ..., "markdown": ..., "figures": [paths]}``."""
    from inquire_opt.running.store import CAMPAIGN_RECORD_FIELDS

    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    tables = auc_by_condition(records)
    atomic_write_text(path / "records.csv", csv_text(records, CAMPAIGN_RECORD_FIELDS))
    if timings:
        fields = list(dict.fromkeys(k for t in timings for k in t))
        atomic_write_text(path / "units.csv", csv_text(timings, fields))
    atomic_write_text(path / "auc.csv", csv_text(auc_rows(tables), ["condition", "agent", "metric", "value", "paper"]))
    md = format_auc_markdown(tables, n_queries=n_queries)
    atomic_write_text(path / "auc.md", md)
    paths = []
    if figures:
        from inquire_opt.reporting.figures import write_figures

        paths = write_figures(records, path / "figures")
    return {"tables": tables, "markdown": md, "figures": paths}


def load_records(folder: "str | os.PathLike") -> tuple[list[dict], list[dict], int | None]:
    """(records, timings, K) of a campaign folder (from its unit files; from its
    ``records.csv`` when the unit files were left out, as in published results)
    or of an ``inquire-opt run`` folder."""
    path = Path(folder)
    if (path / "campaign.json").is_file() and not (path / "units").is_dir() and (path / "records.csv").is_file():
        # a campaign's published results: its tables without the unit files
        from inquire_opt.running.store import CampaignFolder

        config = CampaignFolder(path).config()
        records = read_csv(path / "records.csv")
        timings = read_csv(path / "units.csv") if (path / "units.csv").is_file() else []
        return records, timings, int(config.base.get("n_queries", 20))
    if (path / "campaign.json").is_file():
        from inquire_opt.running.store import CampaignFolder

        cf = CampaignFolder(path)
        config = cf.config()
        experiments = config.experiments()
        records, timings = cf.collect(experiments, config.fingerprint())
        k = next(iter(experiments.values())).n_queries
        if not records:
            raise ConfigurationError(f"{str(path)!r} has no finished units yet")
        return records, timings, k
    if (path / "config.json").is_file() and (path / "records.csv").is_file():
        from inquire_opt.running.config import Condition

        try:
            config = json.loads((path / "config.json").read_text(encoding="utf-8"))
        except ValueError as exc:
            raise ConfigurationError(f"{path / 'config.json'} is corrupt: {exc}") from None
        condition = Condition(config["domain"], bool(config.get("static_state"))).name
        records = [{"condition": condition, **r} for r in read_csv(path / "records.csv")]
        timings = []
        if (path / "units.csv").is_file():
            timings = [{"condition": condition, **r} for r in read_csv(path / "units.csv")]
        return records, timings, int(config.get("n_queries", 20))
    raise ConfigurationError(
        f"{str(path)!r} is neither a campaign folder (campaign.json) nor a run folder (config.json and records.csv)"
    )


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
    from inquire_opt.running.experiment import Unit, run_unit
    from inquire_opt.running.store import CampaignFolder

    experiments = CampaignFolder(folder).config().experiments()
    if condition not in experiments:
        raise ConfigurationError(f"{condition!r} is not a condition of {folder}; it has {sorted(experiments)}")
    records, _ = run_unit(experiments[condition], Unit(agent, task, run))
    return records
