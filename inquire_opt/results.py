"""The run folder: resolved configuration, per-query records, AUC tables.

Layout of a run folder::

    config.json     the resolved configuration and the run's status
    records.csv     one row per (agent, task, run, query index), columns RECORD_FIELDS
    units.csv       one row per finished unit: wall time and teacher statistics
    auc.csv         AUC per agent and metric, beside the paper's value
    auc.md          the same as a Markdown table

Every file is written to a temporary name and renamed into place, so a reader
never sees half a file; records are rewritten after every finished unit, so an
interruption loses at most the unit in progress.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Mapping, Sequence

from .errors import ConfigurationError
from .reference import paper_column, paper_value

__all__ = ["RunFolder", "format_auc_table", "auc_rows", "atomic_write_text", "csv_text", "read_csv"]

METRICS = ("distance", "performance", "cost")


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to a temporary name beside ``path`` (``.NAME.PID.tmp``), flush it
    to disk, and rename it into place: a reader sees the old file or the new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)



def csv_text(rows: Sequence[Mapping], fields: Sequence[str]) -> str:
    """CSV of ``rows`` with columns ``fields`` (others dropped); floats by ``repr`` so
    they read back exactly, ``None`` as an empty cell."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()



def read_csv(path: "str | os.PathLike") -> list[dict]:
    """Rows of a CSV file as dicts of strings (the inverse of :func:`csv_text`)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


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

    def write_auc(self, table: Mapping[str, Mapping[str, float]], domain: str, static_state: bool) -> str:
        md = format_auc_table(table, domain, static_state)
        atomic_write_text(self.path / "auc.csv", csv_text(auc_rows(table, domain, static_state), ["agent", "metric", "value", "paper"]))
        atomic_write_text(self.path / "auc.md", md)
        return md

    def read_records(self) -> list[dict]:
        return read_csv(self.path / "records.csv")
