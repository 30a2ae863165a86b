"""Tables and figures of a campaign (or of one ``inquire-opt run`` folder), from saved records.

:func:`write_report` writes, into a run folder:

    records.csv     every per-query record, with its condition (columnar, one row per query)
    units.csv       wall time and teacher/domain statistics per unit
    auc.csv         condition, agent, metric, value, paper: the AUC of every curve beside Fig. 4
    auc.md          the same as Markdown: one table per metric, a column per condition,
                    each cell "ours (paper)"
    figures/        distance.png, performance.png, cost.png (Figs. 2-3), interaction_types.png (Fig. 1)

The tables are :mod:`inquire_opt.reporting.tables`', the figures
:mod:`inquire_opt.reporting.figures`'.  :func:`load_records`,
:func:`published_units` and :func:`rerun_unit` (which read folders back) live in
:mod:`inquire_opt.reporting.folders` and are importable from here too.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping, Sequence

from inquire_opt._io import atomic_write_text, csv_text
from inquire_opt.reporting.folders import load_records, published_units, rerun_unit
from inquire_opt.reporting.tables import auc_by_condition, auc_rows, format_auc_markdown
from inquire_opt.running.store import CAMPAIGN_RECORD_FIELDS

__all__ = ["write_report", "load_records", "published_units", "rerun_unit"]


def write_report(folder: "str | os.PathLike", records: Sequence[Mapping], timings: Sequence[Mapping] = (), *,
                 n_queries: int | None = None, figures: bool = True) -> dict:
    """Write the tables and figures of ``records`` into ``folder``; returns
    ``{"tables": ..., "markdown": ..., "figures": [paths]}``."""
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
        from inquire_opt.reporting.figures import write_figures  # matplotlib only when drawing

        paths = write_figures(records, path / "figures")
    return {"tables": tables, "markdown": md, "figures": paths}
