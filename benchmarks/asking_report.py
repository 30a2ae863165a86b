"""Tables and figures of benchmarks/bench_asking.py: results/asking/summary.md, docs/asking/*.png.

Reads ``results/asking/DOMAIN/units.jsonl`` (whatever runs have finished: a setting is shown
over the runs it has, and the table says how many).  Part a's value-stopped runs are cut from
the fixed K = 20 runs (:func:`cut_at_value`: a value rule draws nothing and changes nothing
before it fires, so the stopped run is the fixed run's prefix); the units run directly with a
value rule (``value=...`` labels) are compared with their cut and the result printed.  Writes

- ``results/asking/summary.md`` (and ``summary.json``): per domain and setting, the runs,
  the questions asked, the cost spent, the final distance, the distance and cost AUCs (a
  stopped run's last value carried forward over the queries and the cost it did not spend),
  skips and the cost they took, and the wall time (whole unit, selection, update);
- ``docs/asking/stopping.png`` (a), ``docs/asking/answers.png`` (b), ``docs/asking/batches.png`` (c).

    python benchmarks/asking_report.py [--results results/asking] [--docs docs/asking]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from inquire_opt.reporting.curves import cost_steps, mean_std, query_matrix, units

ROOT = Path(__file__).resolve().parents[1]
DOMAINS = {"lds": "linear system (changing state)", "pizza": "pizza (changing state)"}
THRESHOLDS = (0.02, 0.01, 0.005)
PART_A = ["fixed", *(f"cut/value={t:g}" for t in THRESHOLDS)]
#: part b: (teacher's title, [plain INQUIRE, INQUIRE + answer model])
TEACHERS = {
    "skips": "skips 60 % of corrections, 30 % of demonstrations (the issue's teacher)",
    "skips-favourite": "skips 60 % of preferences, 30 % of binary questions (INQUIRE's favourite type)",
}
PART_B = [f"{t}/{a}" for t in TEACHERS for a in ("inquire", "inquire-answers")]
PART_C = ["fixed", "batch5/greedy", "batch5/conditional"]
NAMES = {
    "fixed": "fixed K = 20",
    "batch5/greedy": "B = 5, greedy",
    "batch5/conditional": "B = 5, conditional",
    **{f"{t}/inquire": f"INQUIRE ({t})" for t in TEACHERS},
    **{f"{t}/inquire-answers": f"INQUIRE + answer model ({t})" for t in TEACHERS},
}
COLOURS = {
    "fixed": "#333333",
    "cut/value=0.02": "#d62728",
    "cut/value=0.01": "#ff7f0e",
    "cut/value=0.005": "#2ca02c",
    "skips/inquire": "#ff9896",
    "skips/inquire-answers": "#d62728",
    "skips-favourite/inquire": "#aec7e8",
    "skips-favourite/inquire-answers": "#1f3f9f",
    "batch5/greedy": "#d62728",
    "batch5/conditional": "#2ca02c",
}
MAX_COST = 300


def name(label: str) -> str:
    return NAMES.get(label, label.replace("cut/", "").replace("value=", "value < "))


def cut_at_value(row: dict, threshold: float) -> dict:
    """The unit the rule ``value=threshold`` makes of the fixed unit ``row``: its records up to
    the first query whose best value per unit cost, ``max_t value_t / cost_t`` over the recorded
    values (the agent without an answer model: probability 1), is below the threshold (that
    query not asked; the last kept record says ``stop``), and the clock of the kept selections
    (with the one that stopped) and updates.  A run whose every query passes stops for
    ``"queries"``."""
    costs = row["config"]["costs"]
    records = row["records"]
    k = len(records) - 1
    for i, r in enumerate(records[1:], start=1):
        ratio = max(r[key] / costs[key[len("value_") :]] for key in r if key.startswith("value_"))
        if ratio < threshold:
            k = i - 1
            break
    kept = [dict(r) for r in records[: k + 1]]
    kept[-1]["stop"] = "value" if k < len(records) - 1 else "queries"
    timing = row["timing"]
    select = sum(timing["query_select_seconds"][: k + 1])  # the (k+1)-th selection is the one that stopped
    update = sum(timing["query_update_seconds"][:k])
    return {
        **row,
        "label": f"cut/value={threshold:g}",
        "records": kept,
        "wall_seconds": select + update,
        "timing": {**timing, "select_seconds": select, "update_seconds": update, "stop_query": k},
    }


def check_cuts(rows_by_label: dict[str, list[dict]]) -> tuple[int, int]:
    """(identical, compared): the units run directly with ``value=X`` whose records equal the
    cut of the fixed unit of the same run."""
    fixed = {row["run"]: row for row in rows_by_label.get("fixed", [])}
    same = total = 0
    for t in THRESHOLDS:
        for row in rows_by_label.get(f"value={t:g}", []):
            if row["run"] in fixed:
                total += 1
                same += cut_at_value(fixed[row["run"]], t)["records"] == row["records"]
    return same, total


def batch_select_seconds(rows: list[dict]) -> float:
    """Mean seconds of one batch's selection (a batch's clock is on its first record)."""
    times = [
        t
        for row in rows
        for t, r in zip(row["timing"]["query_select_seconds"], row["records"][1:])
        if r.get("batch") is None or t > 0
    ]
    return float(np.mean(times)) if times else float("nan")


def load(results: Path) -> dict[str, dict[str, list[dict]]]:
    """domain -> label -> unit rows (records, timing, wall seconds)."""
    out: dict[str, dict[str, list[dict]]] = {}
    for domain in DOMAINS:
        path = results / domain / "units.jsonl"
        if not path.exists():
            continue
        for line in path.read_text().splitlines():
            row = json.loads(line)
            out.setdefault(domain, {}).setdefault(row["label"], []).append(row)
        by_label = out.get(domain, {})
        for t in THRESHOLDS:
            by_label[f"cut/value={t:g}"] = [cut_at_value(row, t) for row in by_label.get("fixed", [])]
    return out


def unit_map(rows: list[dict]):
    records = [{**r, "agent": "x"} for row in rows for r in row["records"]]
    return units(records, ("distance", "performance", "cumulative_cost"), condition=False)[("", "x")]


def summary(rows: list[dict]) -> dict:
    um = unit_map(rows)
    last = [row["records"][-1] for row in rows]
    skipped = [[r for r in row["records"][1:] if r.get("skipped") == 1] for row in rows]
    dist = query_matrix(um, "distance", 20)
    return {
        "runs": len(rows),
        "queries": float(np.mean([len(row["records"]) - 1 for row in rows])),
        "cost": float(np.mean([r["cumulative_cost"] for r in last])),
        "cost_sd": float(np.std([r["cumulative_cost"] for r in last])),
        "distance": float(np.mean([r["distance"] for r in last])),
        "distance_sd": float(np.std([r["distance"] for r in last])),
        "distance_at": {k: float(mean_std(dist)[0][k]) for k in (5, 10, 15, 20)},
        "distance_auc": float(mean_std(dist)[0].sum()),
        "cost_auc_200": float(mean_std(cost_steps(um, 200))[0].sum()),
        "cost_auc_300": float(mean_std(cost_steps(um, MAX_COST))[0].sum()),
        "skips": float(np.mean([len(s) for s in skipped])),
        "skip_cost": float(np.mean([sum(r["cost"] for r in s) for s in skipped])),
        "wall_seconds": float(np.mean([row["wall_seconds"] for row in rows])),
        "select_seconds": float(np.mean([row["timing"]["select_seconds"] for row in rows])),
        "update_seconds": float(np.mean([row["timing"]["update_seconds"] for row in rows])),
        "selection_seconds": batch_select_seconds(rows),
        "stops": {r: sum(1 for x in last if x.get("stop") == r) for r in {x.get("stop") for x in last} if r},
        "types": _types(rows),
    }


def _types(rows: list[dict]) -> dict[str, float]:
    counts: dict[str, float] = {}
    for row in rows:
        for r in row["records"][1:]:
            counts[r["interaction"]] = counts.get(r["interaction"], 0) + 1 / len(rows)
    return dict(sorted(counts.items()))


def _figure(ncols: int, title: str) -> tuple[Figure, list]:
    fig = Figure(figsize=(4.6 * ncols, 3.6), dpi=120)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(1, ncols, i + 1) for i in range(ncols)]
    fig.suptitle(title, fontsize=10)
    return fig, axes


def _cost_curve(ax, rows, label, *, lw=1.6, ls="-", title=None):
    mean, std, _ = mean_std(cost_steps(unit_map(rows), MAX_COST), ddof=1 if len(rows) > 1 else 0)
    grid = np.arange(MAX_COST + 1)
    ax.plot(grid, mean, color=COLOURS[label], lw=lw, ls=ls, label=f"{title or name(label)} ({len(rows)} runs)")
    if len(rows) > 1:
        ax.fill_between(grid, mean - std, mean + std, color=COLOURS[label], alpha=0.12, lw=0)


def figure_a(data, path: Path) -> None:
    fig, axes = _figure(len(data), "(a) value stopping: distance against cost spent; markers: where the runs stopped")
    for ax, (domain, by_label) in zip(axes, data.items()):
        if "fixed" in by_label:
            _cost_curve(ax, by_label["fixed"], "fixed")
        for label in PART_A:
            rows = by_label.get(label)
            if not rows:
                continue
            cost = [row["records"][-1]["cumulative_cost"] for row in rows]
            dist = [row["records"][-1]["distance"] for row in rows]
            ax.errorbar(
                np.mean(cost),
                np.mean(dist),
                xerr=np.std(cost),
                yerr=np.std(dist),
                fmt="o",
                color=COLOURS[label],
                capsize=3,
                label=f"stop at {name(label)}" if label != "fixed" else "K = 20: final",
            )
        ax.set(title=DOMAINS[domain], xlabel="cumulative cost", ylabel="distance to w*", xlim=(0, MAX_COST))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)


def figure_b(data, path: Path) -> None:
    fig = Figure(figsize=(4.6 * len(data), 3.4 * len(TEACHERS)), dpi=120)
    FigureCanvasAgg(fig)
    fig.suptitle("(b) a teacher who declines: distance against cost spent (skipped questions cost too)", fontsize=10)
    for i, (teacher, title) in enumerate(TEACHERS.items()):
        for j, (domain, by_label) in enumerate(data.items()):
            ax = fig.add_subplot(len(TEACHERS), len(data), i * len(data) + j + 1)
            for label, agent, lw, ls in (
                (f"{teacher}/inquire", "INQUIRE", 3.0, "-"),
                (f"{teacher}/inquire-answers", "INQUIRE + answer model", 1.4, "--"),
            ):
                if by_label.get(label):
                    _cost_curve(ax, by_label[label], label, lw=lw, ls=ls, title=agent)
            ax.set(xlim=(0, MAX_COST), ylabel="distance to w*")
            ax.set_title(f"{DOMAINS[domain]}\n{title}", fontsize=8)
            if i == len(TEACHERS) - 1:
                ax.set_xlabel("cumulative cost (skipped questions included)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)


def figure_c(data, path: Path) -> None:
    fig, axes = _figure(len(data) + 1, "(c) batches: distance after the same number of answers; wall time per run")
    walls = {}
    for ax, (domain, by_label) in zip(axes, data.items()):
        for label in PART_C:
            rows = by_label.get(label)
            if not rows:
                continue
            mean, std, _ = mean_std(query_matrix(unit_map(rows), "distance", 20), ddof=1 if len(rows) > 1 else 0)
            ax.plot(np.arange(21), mean, color=COLOURS[label], marker=".", label=f"{name(label)} ({len(rows)} runs)")
            if len(rows) > 1:
                ax.fill_between(np.arange(21), mean - std, mean + std, color=COLOURS[label], alpha=0.12, lw=0)
            walls[(domain, label)] = (
                np.mean([r["timing"]["select_seconds"] for r in rows]),
                np.mean([r["timing"]["update_seconds"] for r in rows]),
                batch_select_seconds(rows),
            )
        ax.set(title=DOMAINS[domain], xlabel="answers (query index)", ylabel="distance to w*", xticks=range(0, 21, 5))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    ax = axes[-1]
    keys = list(walls)
    y = np.arange(len(keys))
    sel = [walls[k][0] for k in keys]
    upd = [walls[k][1] for k in keys]
    ax.barh(y, sel, color=[COLOURS[k[1]] for k in keys], label="selection")
    ax.barh(y, upd, left=sel, color="#bbbbbb", label="belief updates")
    ax.set_yticks(y, [f"{k[0]}: {name(k[1])}" for k in keys], fontsize=7)
    for yi, k in zip(y, keys):
        ax.text(
            walls[k][0] + walls[k][1],
            yi,
            f" {walls[k][2]:.1f} s per {'question' if k[1] == 'fixed' else 'batch'}",
            va="center",
            fontsize=6,
        )
    ax.set(
        xlabel="seconds per run (20 answers)", title="wall time", xlim=(0, 1.7 * max(a + b for a, b in zip(sel, upd)))
    )
    ax.invert_yaxis()
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path)


def markdown(table: dict) -> str:
    lines = [
        "# Asking only what is worth it: measurements",
        "",
        "N = 1000, M = 100, K = 20, 10 test states, beta = 20, the paper's costs, seed 0, changing state; "
        "`benchmarks/bench_asking.py`. Final distance and cost: mean (sd) over runs; AUCs with a stopped run's "
        "last value carried forward; wall time per run in seconds (the machine was shared); s per selection: one "
        "question's (B = 1) or one batch's (B = 5) selection. The value-stopped rows are cut from the fixed runs "
        "(`asking_report.cut_at_value`; their wall time is the kept selections' and updates'); the skips rows: "
        "teacher `skips` = `noisy:correction.skip=0.6,demonstration.skip=0.3`, `skips-favourite` = "
        "`noisy:preference.skip=0.6,binary.skip=0.3`. Settings dropped from earlier versions (the weighted "
        "agents under the skipping teacher, the conditional batch before its shortlist) are no longer in "
        "units.jsonl (git history keeps them).",
        "",
    ]
    for domain, by_label in table.items():
        lines += [
            f"## {DOMAINS[domain]}",
            "",
            "| setting | runs | questions | cost spent | final distance | distance at 5/10/15/20 | distance AUC "
            "| cost AUC 0..200 | cost AUC 0..300 | skips (cost) | stops | types asked | wall s (select + update) "
            "| s per selection |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for label, s in by_label.items():
            at = "/".join(f"{s['distance_at'][k]:.3f}" for k in (5, 10, 15, 20))
            stops = ", ".join(f"{k} {v}" for k, v in sorted(s["stops"].items()))
            types = ", ".join(f"{k} {v:.1f}" for k, v in s["types"].items())
            lines.append(
                f"| {name(label)} | {s['runs']} | {s['queries']:.1f} | {s['cost']:.1f} ({s['cost_sd']:.1f}) | "
                f"{s['distance']:.3f} ({s['distance_sd']:.3f}) | {at} | {s['distance_auc']:.3f} | "
                f"{s['cost_auc_200']:.1f} | {s['cost_auc_300']:.1f} | {s['skips']:.1f} ({s['skip_cost']:.0f}) | "
                f"{stops} | {types} | {s['wall_seconds']:.1f} ({s['select_seconds']:.1f} + "
                f"{s['update_seconds']:.1f}) | {s['selection_seconds']:.1f} |"
            )
        lines.append("")
    return "\n".join(lines)


def _rst_table(title: str, header: list[str], rows: list[list[str]]) -> list[str]:
    out = [f".. list-table:: {title}", "   :header-rows: 1", ""]
    for row in [header, *rows]:
        out.append(f"   * - {row[0]}")
        out += [f"     - {cell}" for cell in row[1:]]
    return out + [""]


def rst(table: dict, runs_note: str) -> str:
    """docs/asking/measured.inc: the figures and the tables of the three measurements."""
    lines = [
        "Measured",
        "--------",
        "",
        runs_note,
        "",
        ".. image:: /asking/stopping.png",
        "   :width: 100%",
        "",
        "**(a) Stopping by value.** The cost-weighted INQUIRE with the rule ``value=X`` against the same "
        "runs without it (a stopped run is the first part of its unstopped run: the same draws; here cut from "
        "it).",
        "",
    ]
    for domain, by in table.items():
        rows = [
            [
                name(label),
                str(s["runs"]),
                f"{s['queries']:.1f}",
                f"{s['cost']:.0f} ({s['cost_sd']:.0f})",
                f"{s['distance']:.3f} ({s['distance_sd']:.3f})",
                f"{s['cost_auc_200']:.1f}",
            ]
            for label, s in by.items()
            if label in PART_A
        ]
        lines += _rst_table(
            f"(a) {DOMAINS[domain]}",
            ["setting", "runs", "questions", "cost spent (sd)", "final distance (sd)", "cost AUC 0..200"],
            rows,
        )
    lines += [
        ".. image:: /asking/answers.png",
        "   :width: 100%",
        "",
        "**(b) A teacher who declines.** Two noisy teachers, otherwise the oracle: the issue's "
        "(``skips``: ``correction.skip=0.6,demonstration.skip=0.3``) and one who declines the type INQUIRE "
        "asks most (``skips-favourite``: ``preference.skip=0.6,binary.skip=0.3``); a skipped question costs "
        "its cost.",
        "",
    ]
    for domain, by in table.items():
        rows = [
            [
                name(label),
                str(s["runs"]),
                f"{s['skips']:.1f} ({s['skip_cost']:.0f})",
                f"{s['cost']:.0f}",
                f"{s['distance']:.3f} ({s['distance_sd']:.3f})",
                f"{s['cost_auc_200']:.1f}",
                f"{s['cost_auc_300']:.1f}",
                ", ".join(f"{k} {v:.1f}" for k, v in s["types"].items()),
            ]
            for label, s in by.items()
            if label in PART_B
        ]
        lines += _rst_table(
            f"(b) {DOMAINS[domain]}",
            [
                "agent",
                "runs",
                "skips (their cost)",
                "cost spent",
                "final distance (sd)",
                "cost AUC 0..200",
                "cost AUC 0..300",
                "questions by type",
            ],
            rows,
        )
    lines += [
        ".. image:: /asking/batches.png",
        "   :width: 100%",
        "",
        "**(c) Batches.** The cost-weighted INQUIRE asking B = 5 questions per update against B = 1; "
        "distance after 5, 10, 15 and 20 answers (each a batch's end), and wall time per run (selection + "
        "updates, seconds, on a machine shared with other jobs).",
        "",
    ]
    for domain, by in table.items():
        rows = [
            [
                name(label),
                str(s["runs"]),
                *(f"{s['distance_at'][k]:.3f}" for k in (5, 10, 15, 20)),
                f"{s['distance_auc']:.2f}",
                f"{s['select_seconds']:.0f} + {s['update_seconds']:.0f}",
                f"{s['selection_seconds']:.1f}",
            ]
            for label, s in by.items()
            if label in PART_C
        ]
        lines += _rst_table(
            f"(c) {DOMAINS[domain]}",
            [
                "setting",
                "runs",
                "after 5",
                "after 10",
                "after 15",
                "after 20",
                "distance AUC",
                "wall s per run",
                "s per selection (question or batch)",
            ],
            rows,
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", default=str(ROOT / "results" / "asking"))
    parser.add_argument("--docs", default=str(ROOT / "docs" / "asking"))
    parser.add_argument("--note", default="10 runs, the paper's number", help="what to say of the number of runs")
    args = parser.parse_args(argv)
    results, docs = Path(args.results), Path(args.docs)
    data = load(results)
    if not data:
        raise SystemExit(f"no units.jsonl under {results}: run benchmarks/bench_asking.py first")
    checks = {d: check_cuts(by) for d, by in data.items()}
    for d, (same, total) in checks.items():
        print(f"{d}: {same} of {total} units run directly with a value rule have the records of their cut fixed run")
    data = {
        d: {label: rows for label, rows in by.items() if label in SETTINGS_ORDER and rows} for d, by in data.items()
    }
    table = {
        d: {
            label: summary(rows) for label, rows in sorted(by.items(), key=lambda kv: list(SETTINGS_ORDER).index(kv[0]))
        }
        for d, by in data.items()
    }
    (results / "summary.json").write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    (results / "summary.md").write_text(markdown(table) + "\n")
    docs.mkdir(parents=True, exist_ok=True)
    figure_a(data, docs / "stopping.png")
    figure_b(data, docs / "answers.png")
    figure_c(data, docs / "batches.png")
    check = "; ".join(f"{d}: {same} of {total}" for d, (same, total) in checks.items())
    note = (
        f"N = 1000, M = 100, K = 20, 10 test states, beta = 20, the paper's costs, seed 0, the changing-state "
        f"condition; runs per setting as in the tables ({args.note}). The value-stopped runs are cut from the "
        f"fixed runs; the units also run directly with each rule had exactly the records of their cut ({check}). ``benchmarks/bench_asking.py`` makes the "
        "records (``results/asking/DOMAIN/units.jsonl``), ``benchmarks/asking_report.py`` these tables and "
        "figures; ``results/asking/summary.md`` holds every column."
    )
    (docs / "measured.inc").write_text(rst(table, note) + "\n")
    print(markdown(table))
    return 0


SETTINGS_ORDER = dict.fromkeys([*PART_A, *PART_B, *PART_C])

if __name__ == "__main__":
    raise SystemExit(main())
