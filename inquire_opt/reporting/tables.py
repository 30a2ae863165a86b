"""The AUC tables (Fig. 4), beside the paper's values.

A table is condition -> agent -> metric -> AUC (:func:`auc_by_condition`; the
AUCs are those of :mod:`inquire_opt.reporting.curves`).

- :func:`auc_rows`: its long rows (condition, agent, metric, value, paper), and
  the mean over the paper's columns (condition "mean"), as in ``auc.csv``;
- :func:`format_auc_markdown`: ``auc.md`` of a campaign: one table per metric, a
  row per agent, a column per condition, cells "ours (paper)";
- one condition (an ``inquire-opt run`` folder, agent -> metric -> AUC):
  :func:`condition_rows` (the rows of that condition alone, without the
  condition column), :func:`format_auc_table` (a row per agent, each metric
  beside the paper's value) and :func:`write_auc_tables`.

Every paper value comes from :func:`paper_cell`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

from inquire_opt._io import atomic_write_text, csv_text
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_COLUMNS, condition_name, paper_value
from inquire_opt.reporting.curves import describe, unit_auc, units
from inquire_opt.reporting.ordering import order_agents, order_conditions

__all__ = [
    "METRICS",
    "paper_cell",
    "auc_by_condition",
    "auc_rows",
    "format_auc_markdown",
    "condition_rows",
    "format_auc_table",
    "write_auc_tables",
]

METRICS = ("distance", "performance", "cost")
_BETTER = {"distance": "lower is better", "performance": "higher is better", "cost": "lower is better"}

#: condition -> agent -> metric -> AUC
Tables = Mapping[str, Mapping[str, Mapping[str, float]]]


def paper_cell(metric: str, agent: str, condition: str) -> float | None:
    """The paper's value for ``condition`` (a condition name, or "mean" for its mean column);
    None where the paper has none, as for conditions without a column."""
    return paper_value(metric, agent, condition if condition in PAPER_COLUMNS + ("mean",) else None)


def auc_by_condition(records: Sequence[Mapping]) -> dict[str, dict[str, dict[str, float]]]:
    """condition -> agent -> metric -> AUC (see :func:`curves.auc_table`); conditions in the
    paper's column order, agents in the order they first occur."""
    if not records:
        raise ConfigurationError("no records to summarise")
    by_key = units(records, ("distance", "performance", "cumulative_cost"), purpose="AUC tables")
    tables: dict[str, dict[str, dict[str, float]]] = {
        c: {} for c in order_conditions((c for c, _ in by_key), static_first=True)
    }
    for (cond, agent), unit_map in by_key.items():
        tables[cond][agent] = unit_auc(unit_map, where=describe(cond, agent))
    return tables


def _our_mean(tables: Tables, metric: str, agent: str) -> float | None:
    """Our mean over the paper's columns, over the same cells the paper averages
    (every paper column it has a value for); None unless all of them are present."""
    cells = [c for c in PAPER_COLUMNS if paper_cell(metric, agent, c) is not None]
    if not cells or any(metric not in tables.get(c, {}).get(agent, {}) for c in cells):
        return None
    return sum(tables[c][agent][metric] for c in cells) / len(cells)


def auc_rows(tables: Tables) -> list[dict]:
    """Long rows: condition, agent, metric, value, paper (the mean rows use condition "mean")."""
    rows = []
    agents = order_agents(a for t in tables.values() for a in t)
    for metric in METRICS:
        for agent in agents:
            for cond, table in tables.items():
                if agent in table:
                    rows.append(
                        {"condition": cond, "agent": agent, "metric": metric, "value": table[agent].get(metric),
                         "paper": paper_cell(metric, agent, cond)}
                    )
            mean = _our_mean(tables, metric, agent)
            if mean is not None:
                rows.append({"condition": "mean", "agent": agent, "metric": metric, "value": mean,
                             "paper": paper_cell(metric, agent, "mean")})
    return rows


def _number(x) -> str:
    return "" if x is None else f"{x:.2f}"


def format_auc_markdown(tables: Tables, *, n_queries: int | None = None) -> str:
    """One Markdown table per metric: a row per agent, a column per condition (and
    the mean over the paper's columns when all are present), cells "ours (paper)"."""
    conditions = list(tables)
    agents = order_agents(a for t in tables.values() for a in t)
    show_mean = all(c in tables for c in PAPER_COLUMNS)

    def cell(value, paper) -> str:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return ""
        return _number(value) + (f" ({_number(paper)})" if paper is not None else "")

    out = []
    for metric in METRICS:
        out.append(f"**{metric} AUC** ({_BETTER[metric]}; the paper's Fig. 4 value in parentheses)")
        out.append("")
        head = ["agent"] + conditions + (["mean"] if show_mean else [])
        out.append("| " + " | ".join(head) + " |")
        out.append("|---|" + "---:|" * (len(head) - 1))
        for agent in agents:
            cells = [cell(tables[c].get(agent, {}).get(metric), paper_cell(metric, agent, c)) for c in conditions]
            if show_mean:
                cells.append(cell(_our_mean(tables, metric, agent), paper_cell(metric, agent, "mean")))
            out.append(f"| {agent} | " + " | ".join(cells) + " |")
        out.append("")
    out.append(
        "AUC: the mean curve summed over query indices 0..K; cost: distance summed over cumulative costs 0..200. "
        "The paper's INQUIRE cost value is its cost-weighted condition, shown on inquire-weighted."
    )
    if n_queries is not None and n_queries != 20:
        out.append(f"These runs have K = {n_queries} queries, the paper's 20: the sums compare in shape only.")
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------- one condition (a run folder)


def condition_rows(table: Mapping[str, Mapping[str, float]], domain: str, static_state: bool) -> list[dict]:
    """Rows (agent, metric, value, paper) of one condition's ``table`` (agent -> metric -> AUC):
    :func:`auc_rows` of that condition alone, by agent in ``table``'s order, then by metric."""
    condition = condition_name(domain, static_state)
    agents = list(table)
    rows = [r for r in auc_rows({condition: table}) if r["condition"] == condition]
    rows.sort(key=lambda r: (agents.index(r["agent"]), METRICS.index(r["metric"])))
    return [{k: r[k] for k in ("agent", "metric", "value", "paper")} for r in rows]


def format_auc_table(table: Mapping[str, Mapping[str, float]], domain: str, static_state: bool) -> str:
    """A Markdown table: one row per agent, each metric beside the paper's value."""
    head = "| agent | " + " | ".join(f"{m} | paper" for m in METRICS) + " |"
    rule = "|---|" + "---:|---:|" * len(METRICS)
    cells: dict[str, list[str]] = {}
    for r in condition_rows(table, domain, static_state):
        cells.setdefault(r["agent"], []).extend([_number(r["value"]), _number(r["paper"])])
    lines = [head, rule] + [f"| {agent} | " + " | ".join(c) + " |" for agent, c in cells.items()]
    lines.append("")
    lines.append("AUC over query indices 0..K (distance: lower is better; performance: higher is better);")
    lines.append("cost: distance summed over cumulative costs 0..200 (lower is better).")
    return "\n".join(lines) + "\n"


def write_auc_tables(folder, table: Mapping[str, Mapping[str, float]], domain: str, static_state: bool) -> str:
    """Write ``auc.csv`` and ``auc.md`` of one condition into ``folder``; returns the Markdown."""
    path = Path(folder)
    md = format_auc_table(table, domain, static_state)
    rows = condition_rows(table, domain, static_state)
    atomic_write_text(path / "auc.csv", csv_text(rows, ["agent", "metric", "value", "paper"]))
    atomic_write_text(path / "auc.md", md)
    return md
