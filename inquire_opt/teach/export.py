"""``inquire-opt teach export STUDY``: a study as a run folder, like ``inquire-opt run`` writes.

Each finished session is one run (its records are those :func:`run_unit` returned when the
session finished: the same fields and metrics as ``run``), with two more columns per
query: ``answer_seconds`` (from the query first shown on the page, or ready when it was
never viewed, to the answer) and ``compute_seconds`` (from the previous answer, or the
session's creation, to this query being ready: what the person waited).  ``answers.csv``
holds every saved answer, of unfinished sessions too; ``practice.csv`` the practice questions'
answers (never in the records: the learner never saw them).  ``costs.json`` holds per-type costs
fitted from the answer times (:func:`study_costs`), which ``--costs @costs.json`` reads, so a
pilot study's times set the main study's costs.  A session the researcher withdrew is left out
of all of them.  ``inquire-opt report FOLDER`` works on the result.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from inquire_opt._io import atomic_write_text, csv_text
from inquire_opt.core.costs import fit_costs
from inquire_opt.errors import ConfigurationError
from inquire_opt.reporting.curves import auc_table
from inquire_opt.reporting.tables import write_auc_tables
from inquire_opt.running.experiment import RECORD_FIELDS
from inquire_opt.running.store import RunFolder
from inquire_opt.teach.study import SessionRow, Store

__all__ = ["export_study", "study_costs", "TIMING_FIELDS"]

TIMING_FIELDS = ("session_label", "answer_seconds", "compute_seconds")


def safe_cell(text: str) -> str:
    """``text`` for a CSV cell that a spreadsheet opens: one starting like a formula
    (``= + - @``, a tab or carriage return) gets a leading apostrophe, so it stays text."""
    text = str(text)
    return "'" + text if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text


def _timed(records: list[dict], answers: list[dict], label: str, created: float) -> list[dict]:
    by_k = {a["k"]: a for a in answers}
    out = []
    for r in records:
        k = int(r["query"])
        row = {**r, "session_label": safe_cell(label), "answer_seconds": "", "compute_seconds": ""}
        a = by_k.get(k)
        if a is not None:
            shown = a["viewed_at"] or a["ready_at"]
            if shown is not None:
                row["answer_seconds"] = round(a["answered_at"] - shown, 3)
            # from the previous answer; query 1 has none (the link may be opened long after the
            # session was created), so its computing time is left empty rather than overstated
            if a["ready_at"] is not None and k - 1 in by_k:
                row["compute_seconds"] = round(max(a["ready_at"] - by_k[k - 1]["answered_at"], 0.0), 3)
        out.append(row)
    return out


def study_costs(records: list[dict]) -> dict | None:
    """Per-type costs fitted from the answer times of ``records`` (:func:`~inquire_opt.core.costs.fit_costs`:
    median seconds per type, scaled to the paper's mean cost), with the medians and the number
    of answers they come from; skipped questions count (declining takes time too).  None when
    no record has an answer time."""
    seconds: dict[str, list[float]] = {}
    for r in records:
        if int(r["query"]) > 0 and r.get("interaction") and r.get("answer_seconds") not in ("", None):
            seconds.setdefault(str(r["interaction"]), []).append(float(r["answer_seconds"]))
    seconds = {t: v for t, v in seconds.items() if any(x > 0 for x in v)}
    if not seconds:
        return None
    costs = fit_costs(seconds)
    medians = {t: float(np.median([x for x in v if x > 0])) for t, v in seconds.items()}
    return {
        "costs": costs,
        "median_seconds": medians,
        "answers": {t: len(v) for t, v in seconds.items()},
        "how": "median seconds per type, scaled so that the costs' mean is the paper's mean cost of these types",
    }


#: the columns of answers.csv (practice.csv: the same but ``k`` and ``ready_at``)
ANSWER_FIELDS = ("run", "label", "agent", "k", "interaction", "answer", "ready_at", "viewed_at", "answered_at")


def export_study(store: Store, study: str, out: str | Path) -> tuple[Path, int, int]:
    """Write ``study`` to the new folder ``out``; returns (folder, finished sessions, unfinished)."""
    config = store.study(study)
    sessions = store.sessions(study)
    withdrawn = sum(1 for s in sessions if s.withdrawn is not None)
    sessions = [s for s in sessions if s.withdrawn is None]  # the researcher withdrew them: left out
    rows = _StudyRows()
    for s in sessions:
        rows.add(store, s)
    if not rows.records:
        raise ConfigurationError(f"study {study!r} has no finished session yet ({len(sessions)} started)")
    folder = RunFolder.create(out)
    try:
        settings = {
            **config.to_json(),
            "teacher": "person",
            "runs": len(rows.timings),
            "study": study,
            "unfinished_sessions": rows.unfinished,
            "withdrawn_sessions": withdrawn,
        }
        folder.write_config(settings, status="finished")
        _write_rows(folder, rows)
        write_auc_tables(folder.path, auc_table(rows.records), config.domain, config.static_state)
        fitted = study_costs(rows.records)
        if fitted is not None:  # a pilot study's times set the main study's costs: --costs @costs.json
            atomic_write_text(folder.path / "costs.json", json.dumps(fitted, indent=2, sort_keys=True) + "\n")
    finally:
        folder.close()
    return folder.path, len(rows.timings), rows.unfinished


@dataclass
class _StudyRows:
    """The rows of the export's tables, gathered session by session: the finished sessions'
    records (timed) and units, every session's answers and practice answers."""

    records: list[dict[str, Any]] = field(default_factory=list)
    timings: list[dict[str, Any]] = field(default_factory=list)
    answers: list[dict[str, Any]] = field(default_factory=list)
    practice: list[dict[str, Any]] = field(default_factory=list)
    unfinished: int = 0

    def add(self, store: Store, s: SessionRow) -> None:
        """Session ``s``'s rows (an unfinished one: its answers only)."""
        answers = store.answers(s.token)
        p = store.practice_answer(s.token)
        if p is not None:
            self.practice.append(_practice_row(s, p))
        self.answers += [_answer_row(s, a) for a in answers]
        result = store.results(s.token)
        if result is None:
            self.unfinished += 1
            return
        unit_records, timing = result
        self.records += _timed(unit_records, answers, s.label, s.created)
        self.timings.append({**timing, "session_label": safe_cell(s.label)})


def _who(s: SessionRow) -> dict[str, Any]:
    """The columns that say whose answer a row is."""
    return {"run": s.run, "label": safe_cell(s.label), "agent": s.agent}


def _answer_row(s: SessionRow, a: dict[str, Any]) -> dict[str, Any]:
    return {
        **_who(s),
        "k": a["k"],
        "interaction": a["interaction"],
        "answer": json.dumps(a["answer"]),
        "ready_at": a["ready_at"],
        "viewed_at": a["viewed_at"],
        "answered_at": a["answered_at"],
    }


def _practice_row(s: SessionRow, p: dict[str, Any]) -> dict[str, Any]:
    return {
        **_who(s),
        "interaction": p["interaction"],
        "answer": json.dumps(p["answer"]),
        "viewed_at": p["viewed_at"],
        "answered_at": p["answered_at"],
    }


def _write_rows(folder: RunFolder, rows: _StudyRows) -> None:
    """records.csv (the timing columns last), the units, answers.csv and practice.csv (when any)."""
    keys = [k for r in rows.records for k in r if k not in TIMING_FIELDS]
    folder.write_records(rows.records, list(dict.fromkeys([*RECORD_FIELDS, *keys, *TIMING_FIELDS])))
    folder.write_units(rows.timings)
    atomic_write_text(folder.path / "answers.csv", csv_text(rows.answers, list(ANSWER_FIELDS)))
    if rows.practice:
        fields = [f for f in ANSWER_FIELDS if f not in ("k", "ready_at")]
        atomic_write_text(folder.path / "practice.csv", csv_text(rows.practice, fields))
