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

Every paper value comes from :func:`paper_cell`, and it is shown only beside a cell of
the paper's scale (:func:`paper_mismatch`: K, N, M and the number of runs as in
:data:`inquire_opt.paper.PAPER_CONFIG`); elsewhere the ``paper`` column is empty and
``paper_note`` says why.  The scale of each cell comes from :func:`auc_scales`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from inquire_opt._io import atomic_write_text, csv_text
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_COLUMNS, PAPER_CONFIG, condition_name, paper_value
from inquire_opt.reporting.curves import describe, unit_auc, units
from inquire_opt.reporting.ordering import order_agents, order_conditions

__all__ = [
    "METRICS",
    "paper_cell",
    "paper_mismatch",
    "auc_scales",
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
#: condition -> agent -> {"n_queries", "n_trajectories", "n_weights", "runs"}
Scales = Mapping[str, Mapping[str, Mapping[str, int | None]]]

#: what must equal the paper's for its value to stand beside ours, and its short name
_SCALE = (("n_queries", "K"), ("n_trajectories", "N"), ("n_weights", "M"), ("runs", "runs"))
_PAPER_SCALE = {
    **{k: PAPER_CONFIG[k] for k in ("n_queries", "n_trajectories", "n_weights")},
    "runs": PAPER_CONFIG["runs"] * PAPER_CONFIG["tasks"],
}


def _teacher_name(teacher) -> str | None:
    """The registered name of a configuration's teacher (``"noisy:beta=2"`` -> ``"noisy"``), or
    None when the configuration does not say."""
    return teacher.split(":", 1)[0] if isinstance(teacher, str) else None


def paper_mismatch(scale: Mapping[str, int | None] | None) -> str:
    """Why the paper's value cannot stand beside a cell of ``scale`` (K ``n_queries``, N
    ``n_trajectories``, M ``n_weights``, and ``runs``: the learning runs, tasks x runs, the
    cell averages; ``teacher`` when known); ``""`` when all four are the paper's (K = 20,
    N = 1000, M = 100, 10 runs) and the teacher, when known, is the paper's perfect oracle."""
    if scale is None:
        return "scale unknown (K, N, M, runs)"
    diffs = [
        f"{label} = {'?' if scale.get(key) is None else scale.get(key)} (paper {_PAPER_SCALE[key]})"
        for key, label in _SCALE
        if scale.get(key) != _PAPER_SCALE[key]
    ]
    teacher = _teacher_name(scale.get("teacher"))
    if teacher is not None and teacher != "oracle":
        diffs.append(f"teacher = {teacher} (paper: the perfect oracle)")
    return ", ".join(diffs)


def auc_scales(records: Sequence[Mapping], configs: Mapping[str, Mapping] | None = None) -> dict:
    """condition -> agent -> scale of that cell: K (the largest query index) and runs (the
    (task, run) units) counted in ``records``, N and M from ``configs`` (condition -> a mapping
    with ``n_trajectories``, ``n_weights`` and ``teacher``, e.g. an :class:`ExperimentConfig`'s
    ``to_json()``; None where unknown)."""
    configs = configs or {}
    out: dict = {}
    for (cond, agent), unit_map in units(records, ("distance",), purpose="AUC tables").items():
        config = configs.get(cond, {})
        out.setdefault(cond, {})[agent] = {
            "n_queries": max(max(u) for u in unit_map.values()),
            "n_trajectories": config.get("n_trajectories"),
            "n_weights": config.get("n_weights"),
            "runs": len(unit_map),
            "teacher": config.get("teacher"),
        }
    return out


def _shown_paper(scales: Scales | None, metric: str, agent: str, cond: str) -> tuple[float | None, str]:
    """(the paper's value to show, or None; the note of an empty paper cell)."""
    paper = paper_cell(metric, agent, cond)
    if paper is None:
        return None, "no paper value"
    if cond == "mean":
        mismatches = {
            paper_mismatch((scales or {}).get(c, {}).get(agent))
            for c in PAPER_COLUMNS
            if paper_cell(metric, agent, c) is not None
        }
        why = "; ".join(sorted(mismatches - {""}))
    else:
        why = paper_mismatch((scales or {}).get(cond, {}).get(agent))
    return (paper, "") if not why else (None, f"not the paper's scale: {why}")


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


def auc_rows(tables: Tables, scales: Scales | None = None) -> list[dict]:
    """Long rows: condition, agent, metric, value, paper, paper_note (the mean rows use
    condition "mean"); ``paper`` is empty unless the cell's scale (``scales``, from
    :func:`auc_scales`) is the paper's, and ``paper_note`` then says why."""
    rows = []
    agents = order_agents(a for t in tables.values() for a in t)
    for metric in METRICS:
        for agent in agents:
            for cond, table in tables.items():
                if agent in table:
                    paper, note = _shown_paper(scales, metric, agent, cond)
                    rows.append(
                        {
                            "condition": cond,
                            "agent": agent,
                            "metric": metric,
                            "value": table[agent].get(metric),
                            "paper": paper,
                            "paper_note": note,
                        }
                    )
            mean = _our_mean(tables, metric, agent)
            if mean is not None:
                paper, note = _shown_paper(scales, metric, agent, "mean")
                rows.append(
                    {
                        "condition": "mean",
                        "agent": agent,
                        "metric": metric,
                        "value": mean,
                        "paper": paper,
                        "paper_note": note,
                    }
                )
    return rows


def _number(x) -> str:
    return "" if x is None else f"{x:.2f}"


def _scale_note(tables: Tables, scales: Scales | None) -> str | None:
    """The sentence under a table whose paper values are (partly) withheld, or None."""
    why = sorted(
        {
            paper_mismatch((scales or {}).get(c, {}).get(a))
            for c, t in tables.items()
            for a in t
            if any(paper_cell(m, a, c) is not None for m in METRICS)
        }
        - {""}
    )
    if not why:
        return None
    return (
        "The paper's values are shown only beside cells of its scale (K = 20 queries, N = 1000, M = 100, "
        f"10 runs) and its perfect oracle; these cells have {'; '.join(why)}, so their paper values are left out."
    )


_COST_NOTE = (
    "cost: distance summed over cumulative costs 0..200, a run that spent less held at its last "
    "distance (lower is better)."
)


def format_auc_markdown(tables: Tables, *, n_queries: int | None = None, scales: Scales | None = None) -> str:
    """One Markdown table per metric: a row per agent, a column per condition (and
    the mean over the paper's columns when all are present), cells "ours (paper)" where
    the cell has the paper's scale (``scales``), "ours" alone elsewhere, with a sentence
    saying why.  ``n_queries`` is not used (the scales hold K); kept for callers."""
    conditions = list(tables)
    agents = order_agents(a for t in tables.values() for a in t)
    show_mean = all(c in tables for c in PAPER_COLUMNS)

    def cell(value, paper) -> str:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return ""
        return _number(value) + (f" ({_number(paper)})" if paper is not None else "")

    out = []
    for metric in METRICS:
        shown = any(
            _shown_paper(scales, metric, a, c)[0] is not None
            for a in agents
            for c in conditions + (["mean"] if show_mean else [])
        )
        paper = "; the paper's Fig. 4 value in parentheses" if shown else ""
        out.append(f"**{metric} AUC** ({_BETTER[metric]}{paper})")
        out.append("")
        head = ["agent"] + conditions + (["mean"] if show_mean else [])
        out.append("| " + " | ".join(head) + " |")
        out.append("|---|" + "---:|" * (len(head) - 1))
        for agent in agents:
            cells = [
                cell(tables[c].get(agent, {}).get(metric), _shown_paper(scales, metric, agent, c)[0])
                for c in conditions
            ]
            if show_mean:
                cells.append(cell(_our_mean(tables, metric, agent), _shown_paper(scales, metric, agent, "mean")[0]))
            out.append(f"| {agent} | " + " | ".join(cells) + " |")
        out.append("")
    out.append(
        "AUC: the mean curve summed over query indices 0..K; "
        + _COST_NOTE[0].lower()
        + _COST_NOTE[1:]
        + " The paper's INQUIRE cost value is its cost-weighted condition, shown on inquire-weighted."
    )
    if show_mean:
        out.append(
            "mean: over the paper's columns, for each metric and agent the paper reports (so blank for the "
            "others, such as the cost-weighted INQUIRE's distance)."
        )
    note = _scale_note(tables, scales)
    if note:
        out.append(note)
    return "\n".join(out) + "\n"


# ----------------------------------------------------------------- one condition (a run folder)


def condition_rows(
    table: Mapping[str, Mapping[str, float]],
    domain: str,
    static_state: bool,
    scales: Mapping[str, Mapping] | None = None,
) -> list[dict]:
    """Rows (agent, metric, value, paper, paper_note) of one condition's ``table`` (agent ->
    metric -> AUC; ``scales``: agent -> scale): :func:`auc_rows` of that condition alone, by
    agent in ``table``'s order, then by metric."""
    condition = condition_name(domain, static_state)
    agents = list(table)
    rows = [r for r in auc_rows({condition: table}, {condition: scales or {}}) if r["condition"] == condition]
    rows.sort(key=lambda r: (agents.index(r["agent"]), METRICS.index(r["metric"])))
    return [{k: r[k] for k in ("agent", "metric", "value", "paper", "paper_note")} for r in rows]


def format_auc_table(
    table: Mapping[str, Mapping[str, float]],
    domain: str,
    static_state: bool,
    scales: Mapping[str, Mapping] | None = None,
) -> str:
    """A Markdown table: one row per agent, each metric beside the paper's value where the
    agent's runs have the paper's scale (``scales``: agent -> scale), with a sentence saying
    why the others are empty."""
    head = "| agent | " + " | ".join(f"{m} | paper" for m in METRICS) + " |"
    rule = "|---|" + "---:|---:|" * len(METRICS)
    cells: dict[str, list[str]] = {}
    for r in condition_rows(table, domain, static_state, scales):
        cells.setdefault(r["agent"], []).extend([_number(r["value"]), _number(r["paper"])])
    lines = [head, rule] + [f"| {agent} | " + " | ".join(c) + " |" for agent, c in cells.items()]
    lines.append("")
    lines.append("AUC over query indices 0..K (distance: lower is better; performance: higher is better);")
    lines.append(_COST_NOTE)
    note = _scale_note(
        {condition_name(domain, static_state): table}, {condition_name(domain, static_state): scales or {}}
    )
    if note:
        lines.append(note)
    return "\n".join(lines) + "\n"


def write_auc_tables(
    folder,
    table: Mapping[str, Mapping[str, float]],
    domain: str,
    static_state: bool,
    scales: Mapping[str, Mapping] | None = None,
) -> str:
    """Write ``auc.csv`` and ``auc.md`` of one condition into ``folder``; returns the Markdown."""
    path = Path(folder)
    md = format_auc_table(table, domain, static_state, scales)
    rows = condition_rows(table, domain, static_state, scales)
    atomic_write_text(path / "auc.csv", csv_text(rows, ["agent", "metric", "value", "paper", "paper_note"]))
    atomic_write_text(path / "auc.md", md)
    return md
