"""AUC tables of one domain condition (an ``inquire-opt run`` folder), beside the paper's values."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from inquire_opt._io import atomic_write_text, csv_text
from inquire_opt.paper import paper_column, paper_value

__all__ = ["METRICS", "auc_rows", "format_auc_table", "write_auc_tables"]

METRICS = ("distance", "performance", "cost")

def auc_rows(table: Mapping[str, Mapping[str, float]], domain: str, static_state: bool) -> list[dict]:
    """Rows (agent, metric, value, paper) for every agent and metric."""
    column = paper_column(domain, static_state)
    rows = []
    for agent, values in table.items():
        for metric in METRICS:
            rows.append(
                {
                    "agent": agent,
                    "metric": metric,
                    "value": values.get(metric),
                    "paper": paper_value(metric, agent, column),
                }
            )
    return rows

def format_auc_table(table: Mapping[str, Mapping[str, float]], domain: str, static_state: bool) -> str:
    """A Markdown table: one row per agent, each metric beside the paper's value."""
    column = paper_column(domain, static_state)
    head = "| agent | " + " | ".join(f"{m} | paper" for m in METRICS) + " |"
    rule = "|---|" + "---:|---:|" * len(METRICS)
    lines = [head, rule]

    def fmt(x):
        return "" if x is None else f"{x:.2f}"

    for agent, values in table.items():
        cells = []
        for m in METRICS:
            cells += [fmt(values.get(m)), fmt(paper_value(m, agent, column))]
        lines.append(f"| {agent} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("AUC over query indices 0..K (distance: lower is better; performance: higher is better);")
    lines.append("cost: distance summed over cumulative costs 0..200 (lower is better).")
    return "\n".join(lines) + "\n"


def write_auc_tables(folder, table: Mapping[str, Mapping[str, float]], domain: str, static_state: bool) -> str:
    """Write ``auc.csv`` and ``auc.md`` of one condition into ``folder``; returns the Markdown."""
    path = Path(folder)
    md = format_auc_table(table, domain, static_state)
    atomic_write_text(path / "auc.csv", csv_text(auc_rows(table, domain, static_state), ["agent", "metric", "value", "paper"]))
    atomic_write_text(path / "auc.md", md)
    return md
