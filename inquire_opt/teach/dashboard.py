"""The researcher's dashboard: what every session of a study is doing, and the study's export.

Per session: progress, its answers (type and answer, with the seconds each took, from the
question first shown to the answer), and the robot's current estimate: ``w_mean`` (the
normalised mean of the belief samples, the estimate the records report) and its distance
to the task's reference weights (what participants are asked to teach; a person has no
``w*``, so this says how close they brought the robot to the reference, not how well it
learned *them*).  A running session's estimate is the live belief; a finished one's the
last record; a session this server has not run yet shows none until its link is opened.

The page reloads its table every few seconds (a script; ``<noscript>`` a meta refresh).
"""

from __future__ import annotations

import io
import json
import statistics
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from inquire_opt._io import csv_text
from inquire_opt.core.metrics import distance
from inquire_opt.errors import ConfigurationError
from inquire_opt.teach.export import export_study, safe_cell
from inquire_opt.teach.pages import templates

if TYPE_CHECKING:
    from inquire_opt.teach.app import TeachApp
    from inquire_opt.teach.study import SessionRow

__all__ = ["SESSION_FIELDS", "dashboard_html", "session_summary", "study_archive", "study_summary", "table_html"]

#: the columns of ``sessions.csv`` in the export
SESSION_FIELDS = (
    "run",
    "label",
    "agent",
    "state",
    "answered",
    "skipped",
    "total",
    "median_answer_seconds",
    "created",
    "finished",
    "withdrawn",
    "distance",
    "w_mean",
)


def _state(teach: TeachApp, s: SessionRow, answered: int) -> str:
    runner = teach._runners.get(s.token)
    if s.withdrawn is not None:
        return "withdrawn"
    if s.finished is not None:
        return "finished"
    if runner is not None:  # its phase, as the participant reads it, said of the participant
        return "failed: " + runner.error if runner.error else runner.phase.replace("your", "the participant's")
    return "not opened yet" if not answered else "paused (resumes when opened)"


def _estimate(teach: TeachApp, s: SessionRow) -> tuple[list[float] | None, float | None]:
    """(w_mean, distance to the reference weights) of session ``s``, or (None, None)."""
    if s.finished is not None:
        result = teach.store.results(s.token)
        if result and result[0]:
            last = result[0][-1]
            w = last.get("w_mean")
            w = json.loads(w) if isinstance(w, str) else w
            return (
                np.round(np.asarray(w, float), 3).tolist() if w is not None else None,
                float(last["distance_mean"]) if last.get("distance_mean") is not None else None,
            )
        return None, None
    runner = teach._runners.get(s.token)
    beliefs = getattr(runner, "beliefs", None)
    if runner is None or beliefs is None:
        return None, None
    pending = runner.pending
    mean = (pending.belief if pending is not None else beliefs.latest).mean
    shared = runner.shared
    task = shared.task_cache.get(0)
    away = distance(mean, task.w_star) if task is not None else None
    return np.round(mean, 3).tolist(), (round(float(away), 4) if away is not None else None)


def _seconds(answer: dict) -> float | None:
    shown = answer["viewed_at"] or answer["ready_at"]
    return round(answer["answered_at"] - shown, 2) if shown is not None else None


def session_summary(teach: TeachApp, s: SessionRow, total: int) -> dict[str, Any]:
    """What the dashboard shows of session ``s`` (JSON-able)."""
    answers = teach.store.answers(s.token)
    seconds = [x for x in (_seconds(a) for a in answers) if x is not None]
    w_mean, away = _estimate(teach, s)
    practice = teach.store.practice_answer(s.token)
    return {
        "run": s.run,
        "label": s.label,
        "agent": s.agent,
        "answered": len(answers),
        "total": total,
        "skipped": sum(1 for a in answers if a["answer"] == {"skip": True}),
        "state": _state(teach, s, len(answers)),
        "link": f"{teach.public}/s/{s.token}",
        "median_answer_seconds": round(statistics.median(seconds), 2) if seconds else None,
        "last_answer_seconds": seconds[-1] if seconds else None,
        "answers": [
            {
                "k": a["k"],
                "interaction": a["interaction"],
                "answer": json.dumps(a["answer"])[:60],
                "seconds": _seconds(a),
            }
            for a in answers
        ],
        "practice": {"interaction": practice["interaction"], "answer": json.dumps(practice["answer"])[:60]}
        if practice
        else None,
        "w_mean": w_mean,
        "distance": away,
        "created": s.created,
        "finished": s.finished,
        "withdrawn": s.withdrawn,
    }


def study_summary(teach: TeachApp, study: str) -> dict[str, Any]:
    config = teach.store.study(study)
    sessions = [session_summary(teach, s, config.n_queries) for s in teach.store.sessions(study)]
    counts: dict[str, int] = {}
    for s in sessions:
        key = "running" if s["state"] not in ("finished", "withdrawn", "not opened yet") else s["state"]
        counts[key] = counts.get(key, 0) + 1
    return {
        "study": study,
        "domain": config.domain,
        "queries": config.n_queries,
        "agents": list(config.agents or ()),  # a study's configuration is resolved: never None
        "assignment": teach.store.design(study).get("assignment", "rotate"),
        "sessions": sessions,
        "counts": counts,
        "answers": sum(s["answered"] for s in sessions),
    }


_TABLE = """<table class="list" id="sessions"><thead><tr><th>run</th><th>label</th><th>agent</th><th>progress</th>
<th>state</th><th>seconds per answer<br>(median, last)</th><th>estimate w_mean<br>(distance to reference)</th>
<th>participant link</th><th></th></tr></thead><tbody>
{% for s in summary.sessions %}<tr class="session" data-run="{{ s.run }}" data-answered="{{ s.answered }}" data-state="{{ s.state }}">
<td>{{ s.run }}</td><td>{{ s.label }}</td><td>{{ s.agent }}</td>
<td><div class="progressbar" style="width:90px"><div style="width:{{ (100 * s.answered / s.total)|round(1) }}%"></div></div>
{{ s.answered }} / {{ s.total }}{% if s.skipped %} ({{ s.skipped }} skipped){% endif %}
{% if s.answers or s.practice %}<details><summary>answers</summary>{% if s.practice %}<div class="hint">practice. {{ s.practice.interaction }}: {{ s.practice.answer }}</div>{% endif %}{% for a in s.answers %}<div class="hint">{{ a.k }}. {{ a.interaction }}: {{ a.answer }}{% if a.seconds is not none %} ({{ a.seconds }} s){% endif %}</div>{% endfor %}</details>{% endif %}</td>
<td class="state">{{ s.state }}</td>
<td>{% if s.median_answer_seconds is not none %}{{ s.median_answer_seconds }}, {{ s.last_answer_seconds }}{% else %}&ndash;{% endif %}</td>
<td class="estimate">{% if s.w_mean %}<code>{{ s.w_mean|join(", ") }}</code>{% if s.distance is not none %} ({{ s.distance|round(3) }}){% endif %}{% else %}&ndash;{% endif %}</td>
<td>{% if s.withdrawn %}<s>{{ s.link }}</s>{% else %}<a href="{{ s.link }}">{{ s.link }}</a>{% endif %}</td>
<td>{% if not s.withdrawn %}<form method="post" action="{{ base }}/sessions/{{ s.run }}/withdraw" class="inline">
<button class="withdraw" onclick="return confirm('Withdraw session {{ s.run }}? Its link stops working; its answers stay.')">withdraw</button></form>{% endif %}
<form method="post" action="{{ base }}/sessions/{{ s.run }}/delete" class="inline"><input type="hidden" name="confirm" value="delete">
<button class="delete" onclick="return confirm('Delete session {{ s.run }} and its answers? This cannot be undone.')">delete</button></form></td></tr>
{% endfor %}</tbody></table>
<p id="totals">{{ summary.sessions|length }} session(s), {{ summary.answers }} answer(s){% for k, v in summary.counts|dictsort %}; {{ v }} {{ k }}{% endfor %}.
Updated <span id="updated">{{ updated }}</span>.</p>"""

_DASHBOARD = """{% extends "base" %}{% block title %}Study {{ summary.study }}{% endblock %}{% block body %}
<noscript><meta http-equiv="refresh" content="10"></noscript>
<header><b>Study {{ summary.study }} (researcher view)</b><span>{{ config.domain }}, K = {{ config.n_queries }},
N = {{ config.n_trajectories }}, M = {{ config.n_weights }}, seed {{ config.seed }}</span></header>
<main><section class="card ask"><h3>Sessions</h3>
<div id="table">{{ table|safe }}</div>
<form method="post" action="{{ base }}/sessions"><input name="label" placeholder="label (optional)">
<input name="count" type="number" min="1" max="50" value="1" style="width:4em" aria-label="how many">
<button class="primary" id="new-session">New participant session</button></form>
<p>Download: <a id="export" href="{{ base }}/export.zip">the export (records, answers, report)</a> &middot;
<a id="answers-csv" href="{{ base }}/answers.csv">answers.csv</a> &middot; <a href="{{ base }}/sessions.json">sessions.json</a></p>
<p>Costs: {% for name, cost in config.costs|dictsort %}{{ name }} {{ cost|round(1) }}{{ ", " if not loop.last }}{% endfor %};
agents: {{ config.agents|join(", ") }} ({{ summary.assignment }} assignment).
The estimate's distance is to the task's reference weights (what participants are asked to teach).</p>
</section></main>
<script>
const TABLE = {{ (base + "/table")|tojson }};
async function refresh() {
  try { const r = await fetch(TABLE, {cache: "no-store"}); if (r.ok) {
    const open = [...document.querySelectorAll("#sessions details[open]")].map(d => d.closest("tr").dataset.run);
    document.getElementById("table").innerHTML = await r.text();
    open.forEach(run => { const d = document.querySelector(`#sessions tr[data-run="${run}"] details`); if (d) d.open = true; });
    document.body.dataset.refreshes = String(1 + (+document.body.dataset.refreshes || 0)); } } catch (e) {}
  setTimeout(refresh, {{ refresh_ms }});
}
setTimeout(refresh, {{ refresh_ms }});
</script>{% endblock %}"""


def table_html(teach: TeachApp, study: str, base: str) -> str:
    import time

    summary = study_summary(teach, study)
    return templates.from_string(_TABLE).render(summary=summary, base=base, updated=time.strftime("%H:%M:%S"))


def dashboard_html(teach: TeachApp, study: str, base: str, refresh_ms: int = 3000) -> str:
    summary = study_summary(teach, study)
    return templates.from_string(_DASHBOARD).render(
        summary=summary,
        config=teach.store.study(study),
        base=base,
        refresh_ms=int(refresh_ms),
        table=table_html(teach, study, base),
    )


def answers_csv(teach: TeachApp, study: str) -> str:
    rows = []
    for s in teach.store.sessions(study):
        if s.withdrawn is not None:
            continue  # as the export: a withdrawn session is left out
        rows += [
            {
                "run": s.run,
                "label": safe_cell(s.label),
                "agent": s.agent,
                "k": a["k"],
                "interaction": a["interaction"],
                "answer": json.dumps(a["answer"]),
                "seconds": _seconds(a),
                "ready_at": a["ready_at"],
                "viewed_at": a["viewed_at"],
                "answered_at": a["answered_at"],
            }
            for a in teach.store.answers(s.token)
        ]
    return csv_text(
        rows, ["run", "label", "agent", "k", "interaction", "answer", "seconds", "ready_at", "viewed_at", "answered_at"]
    )


def _report(summary: dict, auc_md: str | None, costs: str | None) -> str:
    lines = [
        f"# Study {summary['study']}",
        "",
        (
            f"{summary['domain']}, K = {summary['queries']}, agents {', '.join(summary['agents'])} "
            f"({summary['assignment']} assignment); {len(summary['sessions'])} session(s), "
            f"{summary['answers']} answer(s)."
        ),
        "",
        "| run | label | agent | state | answered | skipped | median s/answer | distance |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summary["sessions"]:
        cells = [
            s["run"],
            s["label"].replace("|", "/"),
            s["agent"],
            s["state"],
            f"{s['answered']}/{s['total']}",
            s["skipped"],
            s["median_answer_seconds"] if s["median_answer_seconds"] is not None else "",
            s["distance"] if s["distance"] is not None else "",
        ]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    lines += ["", "## Finished sessions: AUC", "", auc_md.strip() if auc_md else "(no finished session yet)", ""]
    if costs:
        lines += ["## Costs fitted from the answer times", "", "```json", costs.strip(), "```", ""]
    return "\n".join(lines)


def study_archive(teach: TeachApp, study: str) -> bytes:
    """A zip of the study's export: the run folder of :func:`~inquire_opt.teach.export.export_study`
    (records of the finished sessions, AUC tables, costs) when a session has finished,
    ``answers.csv`` and ``sessions.csv`` always, and ``report.md`` (sessions and AUC)."""
    summary = study_summary(teach, study)
    buf = io.BytesIO()
    with (
        tempfile.TemporaryDirectory(prefix="inquire-export-") as tmp,
        zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf,
    ):
        folder = Path(tmp) / study
        auc_md = costs = None
        try:
            export_study(teach.store, study, folder)
        except ConfigurationError:  # no finished session yet: the answers and sessions only
            folder.mkdir()
        for path in sorted(folder.rglob("*")):
            if path.is_file() and path.name != ".lock":
                zf.write(path, f"{study}/{path.relative_to(folder)}")
        if (folder / "auc.md").exists():
            auc_md = (folder / "auc.md").read_text(encoding="utf-8")
        if (folder / "costs.json").exists():
            costs = (folder / "costs.json").read_text(encoding="utf-8")
        if not (folder / "answers.csv").exists():
            zf.writestr(f"{study}/answers.csv", answers_csv(teach, study))
        rows = [
            {
                **{k: s[k] for k in SESSION_FIELDS if k in s},
                "label": safe_cell(s["label"]),
                "w_mean": json.dumps(s["w_mean"]) if s["w_mean"] is not None else "",
            }
            for s in summary["sessions"]
        ]
        zf.writestr(f"{study}/sessions.csv", csv_text(rows, SESSION_FIELDS))
        zf.writestr(f"{study}/report.md", _report(summary, auc_md, costs))
    return buf.getvalue()
