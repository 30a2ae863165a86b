"""Tables and figures of benchmarks/bench_asking.py: results/asking/summary.md, docs/asking/*.png.

Reads ``results/asking/DOMAIN/units.jsonl`` (whatever runs have finished: a setting is shown
over the runs it has, and the table says how many) and writes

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
PART_A = ["fixed", "value=0.02", "value=0.01", "value=0.005"]
PART_B = ["skips/inquire-weighted", "skips/inquire-weighted-answers", "skips/inquire", "skips/inquire-answers"]
PART_C = ["fixed", "batch5/greedy", "batch5/conditional"]
NAMES = {"fixed": "fixed K = 20", "batch5/greedy": "B = 5, greedy", "batch5/conditional": "B = 5, conditional",
         "skips/inquire-weighted": "INQUIRE weighted", "skips/inquire-weighted-answers": "weighted + answer model",
         "skips/inquire": "INQUIRE", "skips/inquire-answers": "INQUIRE + answer model"}
COLOURS = {"fixed": "#333333", "value=0.02": "#d62728", "value=0.01": "#ff7f0e", "value=0.005": "#2ca02c",
           "skips/inquire-weighted": "#17becf", "skips/inquire-weighted-answers": "#1f3f9f",
           "skips/inquire": "#9edae5", "skips/inquire-answers": "#9467bd",
           "batch5/greedy": "#d62728", "batch5/conditional": "#2ca02c"}
MAX_COST = 300


def name(label: str) -> str:
    return NAMES.get(label, label.replace("value=", "value < "))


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


def _cost_curve(ax, rows, label, *, lw=1.6):
    mean, std, _ = mean_std(cost_steps(unit_map(rows), MAX_COST), ddof=1 if len(rows) > 1 else 0)
    grid = np.arange(MAX_COST + 1)
    ax.plot(grid, mean, color=COLOURS[label], lw=lw, label=f"{name(label)} ({len(rows)} runs)")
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
            ax.errorbar(np.mean(cost), np.mean(dist), xerr=np.std(cost), yerr=np.std(dist), fmt="o",
                        color=COLOURS[label], capsize=3,
                        label=f"stop at {name(label)}" if label != "fixed" else "K = 20: final")
        ax.set(title=DOMAINS[domain], xlabel="cumulative cost", ylabel="distance to w*", xlim=(0, MAX_COST))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)


def figure_b(data, path: Path) -> None:
    fig, axes = _figure(len(data), "(b) a teacher who skips 60 % of corrections, 30 % of demonstrations: "
                                   "distance against cost spent (skips included)")
    for ax, (domain, by_label) in zip(axes, data.items()):
        for label in PART_B:
            if by_label.get(label):
                _cost_curve(ax, by_label[label], label, lw=2.0 if "weighted" in label else 1.2)
        ax.set(title=DOMAINS[domain], xlabel="cumulative cost (skipped questions included)", ylabel="distance to w*",
               xlim=(0, MAX_COST))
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
            walls[(domain, label)] = (np.mean([r["timing"]["select_seconds"] for r in rows]),
                                      np.mean([r["timing"]["update_seconds"] for r in rows]))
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
    ax.set(xlabel="seconds per run (20 answers)", title="wall time")
    ax.invert_yaxis()
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)


def markdown(table: dict) -> str:
    lines = ["# Asking only what is worth it: measurements", "",
             "N = 1000, M = 100, K = 20, 10 test states, beta = 20, the paper's costs, seed 0, changing state; "
             "`benchmarks/bench_asking.py`. Final distance and cost: mean (sd) over runs; AUCs with a stopped run's "
             "last value carried forward; wall time per run in seconds (the machine was shared).", ""]
    for domain, by_label in table.items():
        lines += [f"## {DOMAINS[domain]}", "",
                  "| setting | runs | questions | cost spent | final distance | distance at 5/10/15/20 | distance AUC "
                  "| cost AUC 0..200 | cost AUC 0..300 | skips (cost) | stops | types asked | wall s (select + update) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for label, s in by_label.items():
            at = "/".join(f"{s['distance_at'][k]:.3f}" for k in (5, 10, 15, 20))
            stops = ", ".join(f"{k} {v}" for k, v in sorted(s["stops"].items()))
            types = ", ".join(f"{k} {v:.1f}" for k, v in s["types"].items())
            lines.append(f"| {name(label)} | {s['runs']} | {s['queries']:.1f} | {s['cost']:.1f} ({s['cost_sd']:.1f}) | "
                         f"{s['distance']:.3f} ({s['distance_sd']:.3f}) | {at} | {s['distance_auc']:.3f} | "
                         f"{s['cost_auc_200']:.1f} | {s['cost_auc_300']:.1f} | {s['skips']:.1f} ({s['skip_cost']:.0f}) | "
                         f"{stops} | {types} | {s['wall_seconds']:.1f} ({s['select_seconds']:.1f} + "
                         f"{s['update_seconds']:.1f}) |")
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
    lines = ["Measured", "--------", "", runs_note, "",
             ".. image:: /asking/stopping.png", "   :width: 100%", "",
             "**(a) Stopping by value.** The cost-weighted INQUIRE with the rule ``value=X`` against the same "
             "runs without it (a stopped run is the first part of its unstopped run: the same draws).", ""]
    for domain, by in table.items():
        rows = [[name(l), str(s["runs"]), f"{s['queries']:.1f}", f"{s['cost']:.0f} ({s['cost_sd']:.0f})",
                 f"{s['distance']:.3f} ({s['distance_sd']:.3f})", f"{s['cost_auc_200']:.1f}"]
                for l, s in by.items() if l in PART_A]
        lines += _rst_table(f"(a) {DOMAINS[domain]}", ["setting", "runs", "questions", "cost spent (sd)",
                                                        "final distance (sd)", "cost AUC 0..200"], rows)
    lines += [".. image:: /asking/answers.png", "   :width: 100%", "",
              "**(b) A teacher who declines.** Noisy teacher ``correction.skip=0.6,demonstration.skip=0.3`` "
              "(otherwise the oracle); a skipped question costs its cost.", ""]
    for domain, by in table.items():
        rows = [[name(l), str(s["runs"]), f"{s['skips']:.1f} ({s['skip_cost']:.0f})", f"{s['cost']:.0f}",
                 f"{s['distance']:.3f} ({s['distance_sd']:.3f})", f"{s['cost_auc_200']:.1f}", f"{s['cost_auc_300']:.1f}",
                 ", ".join(f"{k} {v:.1f}" for k, v in s["types"].items())]
                for l, s in by.items() if l in PART_B]
        lines += _rst_table(f"(b) {DOMAINS[domain]}", ["agent", "runs", "skips (their cost)", "cost spent",
                                                        "final distance (sd)", "cost AUC 0..200", "cost AUC 0..300",
                                                        "questions by type"], rows)
    lines += [".. image:: /asking/batches.png", "   :width: 100%", "",
              "**(c) Batches.** The cost-weighted INQUIRE asking B = 5 questions per update against B = 1; "
              "distance after 5, 10, 15 and 20 answers (each a batch's end), and wall time per run (selection + "
              "updates, seconds, on a machine shared with other jobs).", ""]
    for domain, by in table.items():
        rows = [[name(l), str(s["runs"]), *(f"{s['distance_at'][k]:.3f}" for k in (5, 10, 15, 20)),
                 f"{s['distance_auc']:.2f}", f"{s['select_seconds']:.0f} + {s['update_seconds']:.0f}"]
                for l, s in by.items() if l in PART_C]
        lines += _rst_table(f"(c) {DOMAINS[domain]}", ["setting", "runs", "after 5", "after 10", "after 15",
                                                        "after 20", "distance AUC", "wall s"], rows)
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", default=str(ROOT / "results" / "asking"))
    parser.add_argument("--docs", default=str(ROOT / "docs" / "asking"))
    parser.add_argument("--note", default="the paper's 10 runs were more than the session's shared cores allowed",
                        help="what to say of the number of runs")
    args = parser.parse_args(argv)
    results, docs = Path(args.results), Path(args.docs)
    data = load(results)
    if not data:
        raise SystemExit(f"no units.jsonl under {results}: run benchmarks/bench_asking.py first")
    table = {d: {label: summary(rows) for label, rows in sorted(by.items(), key=lambda kv: list(SETTINGS_ORDER).index(kv[0]))}
             for d, by in data.items()}
    (results / "summary.json").write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
    (results / "summary.md").write_text(markdown(table) + "\n")
    docs.mkdir(parents=True, exist_ok=True)
    figure_a(data, docs / "stopping.png")
    figure_b(data, docs / "answers.png")
    figure_c(data, docs / "batches.png")
    note = (f"N = 1000, M = 100, K = 20, 10 test states, beta = 20, the paper's costs, seed 0, the changing-state "
            f"condition; runs per setting as in the tables ({args.note}). ``benchmarks/bench_asking.py`` makes the "
            "records (``results/asking/DOMAIN/units.jsonl``), ``benchmarks/asking_report.py`` these tables and "
            "figures; ``results/asking/summary.md`` holds every column.")
    (docs / "measured.inc").write_text(rst(table, note) + "\n")
    print(markdown(table))
    return 0


SETTINGS_ORDER = dict.fromkeys([*PART_A, *PART_B, *PART_C])

if __name__ == "__main__":
    raise SystemExit(main())
