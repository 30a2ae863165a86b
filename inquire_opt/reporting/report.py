"""Tables and figures of a campaign (or of one ``inquire-opt run`` folder), from saved records.

:func:`write_report` writes the derived files into a folder:

    auc.csv         condition, agent, metric, value, paper: the AUC of every curve beside Fig. 4
    auc.md          the same as Markdown: one table per metric, a column per condition,
                    each cell "ours (paper)"
    figures/        distance.png, performance.png, cost.png (Figs. 2-3), interaction_types.png (Fig. 1)

and, only when asked (``write_records``: a campaign writing its own folder, or a
report folder made by :func:`report_folder`), ``records.csv`` (every column of
the records, unknown ones kept) and ``units.csv``.

:func:`report_folder` is ``inquire-opt report``: it never rewrites records.  In
place it writes the derived files only; with ``out`` it writes into a folder that
is empty, absent, or a report folder it made before (marked by
:data:`REPORT_MARKER`), with a copy of the records, and refuses anything else.

The tables are :mod:`inquire_opt.reporting.tables`', the figures
:mod:`inquire_opt.reporting.figures`'.  :func:`load_records`,
:func:`published_units` and :func:`rerun_unit` (which read folders back) live in
:mod:`inquire_opt.reporting.folders` and are importable from here too.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Mapping, Sequence

from inquire_opt._io import atomic_write_bytes, atomic_write_text, check_inside, csv_text
from inquire_opt.errors import ConfigurationError
from inquire_opt.reporting.folders import load_records, published_units, rerun_unit
from inquire_opt.reporting.tables import auc_by_condition, auc_rows, format_auc_markdown
from inquire_opt.running.store import CAMPAIGN_RECORD_FIELDS

__all__ = ["write_report", "report_folder", "REPORT_MARKER", "load_records", "published_units", "rerun_unit"]

#: the file that marks a folder made by ``inquire-opt report --out``
REPORT_MARKER = ".inquire-opt-report"


def write_report(folder: "str | os.PathLike", records: Sequence[Mapping], timings: Sequence[Mapping] = (), *,
                 n_queries: int | None = None, figures: bool = True, write_records: bool = False) -> dict:
    """Write the tables and figures of ``records`` into ``folder`` (and ``records.csv`` /
    ``units.csv`` only with ``write_records``); returns
    ``{"tables": ..., "markdown": ..., "figures": [paths]}``."""
    path = Path(folder)
    tables = auc_by_condition(records)  # bad records fail here, before anything is written
    md = format_auc_markdown(tables, n_queries=n_queries)
    try:
        path.mkdir(parents=True, exist_ok=True)
        for derived in ("records.csv", "units.csv", "auc.csv", "auc.md", "figures"):
            check_inside(path, path / derived)  # no symbolic link out of the folder
        if write_records:
            fields = list(dict.fromkeys([*CAMPAIGN_RECORD_FIELDS, *(k for r in records for k in r)]))
            atomic_write_text(path / "records.csv", csv_text(records, fields))
            if timings:
                atomic_write_text(path / "units.csv", csv_text(timings, list(dict.fromkeys(k for t in timings for k in t))))
        atomic_write_text(path / "auc.csv", csv_text(auc_rows(tables), ["condition", "agent", "metric", "value", "paper"]))
        atomic_write_text(path / "auc.md", md)
        paths = []
        if figures:
            from inquire_opt.reporting.figures import write_figures  # matplotlib only when drawing

            paths = write_figures(records, path / "figures")
    except OSError as exc:
        raise ConfigurationError(f"cannot write the report into {str(path)!r}: {exc.strerror or exc}") from None
    except ValueError as exc:  # check_inside
        raise ConfigurationError(str(exc)) from None
    return {"tables": tables, "markdown": md, "figures": paths}


def report_folder(folder: "str | os.PathLike", out: "str | os.PathLike | None" = None, *, figures: bool = True) -> dict:
    """``inquire-opt report FOLDER [--out OUT]``: the report of ``folder``'s records, in
    place (derived files only) or into ``out`` (see the module docstring)."""
    source = Path(folder)
    target = Path(out) if out is not None else source
    in_place = target.resolve() == source.resolve()
    if not in_place:
        _check_report_out(target)
    records, timings, k = load_records(source)
    if in_place:
        return write_report(source, records, timings, n_queries=k, figures=figures)
    try:
        target.mkdir(parents=True, exist_ok=True)
        atomic_write_text(target / REPORT_MARKER, json.dumps({"report_of": str(source.resolve())}) + "\n")
        if (source / "units").is_dir() or not (source / "records.csv").is_file():
            copy = False  # records from unit files: written from them below
        else:  # a copy of the saved records, byte for byte (every column kept)
            copy = True
            for name in ("records.csv", "units.csv"):
                if (source / name).is_file():
                    atomic_write_bytes(target / name, (source / name).read_bytes())
    except OSError as exc:
        raise ConfigurationError(f"cannot write the report into {str(target)!r}: {exc.strerror or exc}") from None
    return write_report(target, records, timings, n_queries=k, figures=figures, write_records=not copy)


def _check_report_out(target: Path) -> None:
    if not target.exists():
        return
    if not target.is_dir():
        raise ConfigurationError(f"--out {str(target)!r} is a file, not a folder; choose another --out")
    if any(target.iterdir()) and not (target / REPORT_MARKER).is_file():
        raise ConfigurationError(
            f"--out {str(target)!r} holds files and is not a folder made by inquire-opt report (no {REPORT_MARKER}); "
            "nothing was written: choose an empty or new folder"
        )
