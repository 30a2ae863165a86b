"""Tables and figures of a campaign (or of one ``inquire-opt run`` folder), from saved records.

:func:`write_report` writes the derived files into a folder:

    auc.csv         condition, agent, metric, value, paper, paper_note: the AUC of every curve
                    beside Fig. 4 (the paper's value only for cells of its scale; the note says why not)
    auc.md          the same as Markdown: one table per metric, a column per condition,
                    each cell "ours (paper)"
    states.md       only for agents that chose their query state: the state-selection study's
                    table (:mod:`inquire_opt.reporting.states`, with figures/states.*)
    figures/        the curves (Figs. 2-3) and the interaction-type heatmaps (Fig. 1), each as
                    PNG, PDF and SVG (:func:`inquire_opt.reporting.figures.write_figures`)

and, only when asked (``write_records``: a campaign writing its own folder, or a
report folder made by :func:`report_folder`), ``records.csv`` (every column of
the records, unknown ones kept) and ``units.csv``.

:func:`report_folder` is ``inquire-opt report``: it never rewrites records.  In
place it writes the derived files only; with ``out`` it writes into a folder that
is empty, absent, or a report folder it made before (marked by
:data:`REPORT_MARKER`), with a copy of the records, and refuses anything else.

The tables are :mod:`inquire_opt.reporting.tables`', the figures
:mod:`inquire_opt.reporting.figures`'.  :func:`load_records`,
:func:`published_units` and :func:`rerun_unit` and :func:`load_configs` (which read folders back) live in
:mod:`inquire_opt.reporting.folders` and are importable from here too.
"""

from __future__ import annotations

import json
import os
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from inquire_opt._io import FolderLock, atomic_write_bytes, atomic_write_text, check_inside, csv_text
from inquire_opt.errors import ConfigurationError
from inquire_opt.reporting.folders import load_configs, load_records, published_units, rerun_unit
from inquire_opt.reporting.states import chooses_states, state_descriptions, write_states_report
from inquire_opt.reporting.tables import auc_by_condition, auc_rows, auc_scales, format_auc_markdown
from inquire_opt.running.records import TIME_FIELDS, record_fields, time_rows, unit_rows

__all__ = [
    "write_report",
    "check_report",
    "report_folder",
    "report_campaign",
    "REPORT_MARKER",
    "load_records",
    "load_configs",
    "published_units",
    "rerun_unit",
]

#: the file that marks a folder made by ``inquire-opt report --out``
REPORT_MARKER = ".inquire-opt-report"


def write_report(
    folder: str | os.PathLike,
    records: Sequence[Mapping],
    timings: Sequence[Mapping] = (),
    *,
    n_queries: int | None = None,
    figures: bool = True,
    write_records: bool = False,
    configs: Mapping[str, Mapping] | None = None,
    figure_options: Mapping | None = None,
) -> dict:
    """Write the tables and figures of ``records`` into ``folder`` (and ``records.csv`` /
    ``units.csv`` / ``times.csv`` only with ``write_records``); returns
    ``{"tables": ..., "markdown": ..., "figures": [paths]}``.

    ``configs`` (condition -> its configuration, e.g. :func:`load_configs`) gives N and M,
    without which no paper value is shown (a table compares like with like);
    ``figure_options`` go to :func:`inquire_opt.reporting.figures.write_figures`
    (``conditions``, ``agents``, ``formats``)."""
    path = Path(folder)
    tables, scales = check_report(
        records, n_queries=n_queries, figures=figures, configs=configs, figure_options=figure_options
    )
    md = format_auc_markdown(tables, n_queries=n_queries, scales=scales)
    try:
        path.mkdir(parents=True, exist_ok=True)
        for derived in ("records.csv", "units.csv", "times.csv", "auc.csv", "auc.md", "figures"):
            check_inside(path, path / derived)  # no symbolic link out of the folder
        if write_records:
            fields = record_fields(records)
            atomic_write_text(path / "records.csv", csv_text(records, fields))
            if timings:
                rows = unit_rows(timings)
                atomic_write_text(path / "units.csv", csv_text(rows, list(dict.fromkeys(k for t in rows for k in t))))
                times = time_rows(timings)
                if times:
                    atomic_write_text(
                        path / "times.csv", csv_text(times, ["condition", "agent", "task", "run", *TIME_FIELDS])
                    )
        atomic_write_text(
            path / "auc.csv",
            csv_text(auc_rows(tables, scales), ["condition", "agent", "metric", "value", "paper", "paper_note"]),
        )
        atomic_write_text(path / "auc.md", md)
        paths = []
        if figures:
            from inquire_opt.reporting.figures import write_figures  # matplotlib only when drawing

            paths = write_figures(records, path / "figures", **dict(figure_options or {}))
        if chooses_states(records):  # agents that chose their query state: the study's table and figure
            paths += write_states_report(
                path, records, timings, figures=figures, descriptions=state_descriptions(configs)
            )[1:]
    except OSError as exc:
        raise ConfigurationError(f"cannot write the report into {str(path)!r}: {exc.strerror or exc}") from None
    except ValueError as exc:  # check_inside
        raise ConfigurationError(str(exc)) from None
    return {"tables": tables, "markdown": md, "figures": paths}


def check_report(
    records: Sequence[Mapping],
    *,
    n_queries: int | None = None,
    figures: bool = True,
    configs: Mapping[str, Mapping] | None = None,
    figure_options: Mapping | None = None,
):
    """``(tables, scales)`` of ``records``; raises what :func:`write_report` would raise for these
    records and options (impossible values, unknown formats or agents), before anything is written."""
    tables = auc_by_condition(records)
    scales = auc_scales(records, configs)
    if figures and figure_options:
        from inquire_opt.reporting.figures import check_figure_options

        check_figure_options(records, **dict(figure_options))
    return tables, scales


def report_campaign(folder, records: Sequence[Mapping], timings: Sequence[Mapping]) -> dict:
    """The ``finish`` of :func:`inquire_opt.run_campaign` that ``inquire-opt reproduce`` uses:
    the campaign's tables, figures, ``records.csv``, ``units.csv`` and ``times.csv`` in its
    folder (``folder``: a :class:`~inquire_opt.running.store.CampaignFolder` or a path)."""
    path = Path(getattr(folder, "path", folder))
    configs = load_configs(path)
    k = max((c.get("n_queries", 0) for c in configs.values()), default=None)
    return write_report(path, records, timings, n_queries=k, write_records=True, configs=configs)


def report_folder(
    folder: str | os.PathLike,
    out: str | os.PathLike | None = None,
    *,
    figures: bool = True,
    figure_options: Mapping | None = None,
    plugins: Collection[str] | None = (),
) -> dict:
    """``inquire-opt report FOLDER [--out OUT]``: the report of ``folder``'s records, in
    place (derived files only) or into ``out`` (see the module docstring).  The folder is
    read under a shared lock (a folder that a run or campaign is writing is refused) and
    verified (:func:`load_records`); every option is checked before anything is written;
    ``plugins``: the modules the folder may import (``None``: the folder is trusted)."""
    source = Path(folder)
    target = Path(out) if out is not None else source
    in_place = target.resolve() == source.resolve()
    if not in_place:
        if source.resolve() in target.resolve().parents:
            raise ConfigurationError(
                f"--out {str(target)!r} is inside {str(source)!r}, the folder reported: a report "
                "there would be taken for the folder's own files; choose a folder outside it"
            )
        _check_report_out(target)
    with FolderLock(source).shared():  # no writer while the records are read (and the report written in place)
        records, timings, k = load_records(source, plugins=plugins)
        options: dict[str, Any] = {  # the keyword arguments of check_report and write_report
            "n_queries": k,
            "figures": figures,
            "configs": load_configs(source, plugins=plugins),
            "figure_options": figure_options,
        }
        check_report(records, **options)  # bad records or options: before anything is written
        if in_place:
            return write_report(source, records, timings, **options)
        copy = not (source / "units").is_dir() and (source / "records.csv").is_file()
        try:
            target.mkdir(parents=True, exist_ok=True)
            atomic_write_text(target / REPORT_MARKER, json.dumps({"report_of": str(source.resolve())}) + "\n")
            if copy:  # a copy of the saved records, byte for byte (every column kept)
                for name in ("records.csv", "units.csv", "times.csv"):
                    if (source / name).is_file():
                        atomic_write_bytes(target / name, (source / name).read_bytes())
        except OSError as exc:
            raise ConfigurationError(f"cannot write the report into {str(target)!r}: {exc.strerror or exc}") from None
        return write_report(target, records, timings, write_records=not copy, **options)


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
