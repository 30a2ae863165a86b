"""The robustness study's report: distance AUC against teacher noise, and INQUIRE's type mix.

:func:`write_robustness_report` writes into the study folder, from the records of every
noise level's campaign (:mod:`inquire_opt.running.robustness_campaigns`)::

    auc.csv, auc.md     level, condition, agent: the distance AUC (sum over queries 0..K of
                        the mean distance curve), its standard deviation over runs, and the
                        best agent of every level and condition; auc.md also the paired
                        comparison below
    paired.csv          level: INQUIRE with per-type betas minus INQUIRE with one beta, paired
                        by run, mean over the conditions (:func:`paired_difference`)
    type_mix.csv        level, condition, agent, type: the fraction of queries 1..K that asked it
    figures/auc_vs_noise.png   distance AUC against the noise level, a panel per condition, a line per agent
    figures/type_mix.png       the types INQUIRE (one beta, per-type betas) asks at each noise level
                               (fractions from :func:`inquire_opt.reporting.heatmaps.interaction_fractions`)
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from inquire_opt._io import atomic_write_text, csv_text
from inquire_opt.reporting.heatmaps import INTERACTION_TYPES, interaction_fractions
from inquire_opt.reporting.style import agent_color, agent_label, condition_label, new_figure, save, titled

__all__ = ["auc_by_level", "paired_difference", "type_mix", "write_robustness_report", "TYPE_MIX_AGENTS"]

#: the agents whose type mix is drawn
TYPE_MIX_AGENTS = ("inquire", "inquire-betas")
TYPES = INTERACTION_TYPES  # the paper's four, in its order


def _unit_aucs(recs: Iterable[Mapping]) -> dict[tuple[str, str], dict[tuple, float]]:
    """(condition, agent) -> (task, run) -> the learning run's distance AUC (the sum over queries)."""
    sums: dict[tuple[str, str], dict[tuple, float]] = defaultdict(lambda: defaultdict(float))
    for r in recs:
        sums[(str(r["condition"]), str(r["agent"]))][(r["task"], r["run"])] += float(r["distance"])
    return sums


def auc_by_level(records: Mapping[str, Sequence[Mapping]]) -> list[dict]:
    """One row per (level, condition, agent): the mean distance AUC over its runs (the sum over
    queries 0..K of the distance), its sample standard deviation and the number of runs."""
    rows = []
    for level, recs in records.items():
        for (condition, agent), by_unit in _unit_aucs(recs).items():
            values = np.array(list(by_unit.values()))
            rows.append(
                {
                    "level": level,
                    "condition": condition,
                    "agent": agent,
                    "distance_auc": float(values.mean()),
                    "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
                    "runs": len(values),
                }
            )
    return rows


def paired_difference(
    records: Mapping[str, Sequence[Mapping]], agent: str = "inquire-betas", reference: str = "inquire"
) -> list[dict]:
    """One row per level: ``agent``'s distance AUC minus ``reference``'s, paired by learning run
    (the same task, run and hence the same states, ground truth and teacher draws), averaged over
    the conditions both ran; its mean over runs, standard error, and how many runs ``agent`` was
    ahead (lower AUC), behind, or equal (within 1e-9)."""
    rows = []
    for level, recs in records.items():
        aucs = _unit_aucs(r for r in recs if r["agent"] in (agent, reference))
        per_run: dict[tuple, list[float]] = defaultdict(list)
        for (condition, a), by_unit in aucs.items():
            theirs = aucs.get((condition, reference), {}) if a == agent else {}
            for unit in (u for u in by_unit if u in theirs):  # in record order: a reproducible mean
                per_run[unit].append(by_unit[unit] - theirs[unit])
        if not per_run:
            continue
        d = np.array([np.mean(v) for v in per_run.values()])
        rows.append(
            {
                "level": level,
                "difference": float(d.mean()),
                "se": float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else math.nan,
                "runs": len(d),
                "ahead": int(np.sum(d < -1e-9)),
                "behind": int(np.sum(d > 1e-9)),
                "equal": int(np.sum(np.abs(d) <= 1e-9)),
            }
        )
    return rows


def _paired_markdown(rows: Sequence[Mapping]) -> list[str]:
    if not rows:
        return []
    out = [
        "## Per-type betas against one beta, paired by run",
        "",
        "INQUIRE with per-type betas minus INQUIRE with one beta: the distance AUC of each learning run "
        "(the same states, ground truth and teacher draws for both), averaged over the conditions; mean over "
        "runs +- standard error, and the runs in which per-type betas were ahead (lower), behind or equal.",
        "",
        "| level | difference | runs | ahead | behind | equal |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['level']} | {r['difference']:+.4f} +- {r['se']:.4f} | {r['runs']} | {r['ahead']} | "
            f"{r['behind']} | {r['equal']} |"
        )
    return out + [""]


def type_mix(records: Mapping[str, Sequence[Mapping]], agents: Sequence[str] = TYPE_MIX_AGENTS) -> list[dict]:
    """One row per (level, condition, agent, type): the fraction of queries 1..K of the agent's
    runs that asked the type (the mean over queries of the heatmaps' fractions); NaN for a
    type that no agent of the level asked in that condition (e.g. one the domain does not offer)."""
    rows = []
    for level, recs in records.items():
        present = {(str(r["condition"]), str(r["agent"])) for r in recs}
        asked = {(str(r["condition"]), str(r["interaction"])) for r in recs}
        for condition in dict.fromkeys(str(r["condition"]) for r in recs):
            for agent in agents:
                if (condition, agent) not in present:
                    continue
                _, frac = interaction_fractions(recs, agent, condition, TYPES)
                for t, f in zip(TYPES, np.nanmean(frac, axis=1)):
                    rows.append(
                        {
                            "level": level,
                            "condition": condition,
                            "agent": agent,
                            "type": t,
                            "fraction": float(f) if (condition, t) in asked else math.nan,
                        }
                    )
    return rows


def _markdown(
    rows: list[dict], levels: Sequence[str], descriptions: Mapping[str, str], paired: Sequence[dict] = ()
) -> str:
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    cell = {(r["level"], r["condition"], r["agent"]): r for r in rows}
    runs = sorted({r["runs"] for r in rows})
    out = [
        "# Robustness study: distance AUC (lower is better) against teacher noise",
        "",
        f"Distance AUC: the sum over queries 0..K of the distance to w*, mean over {'/'.join(map(str, runs))} "
        "runs (+- sample standard deviation); best agent of each column in bold.",
        "",
    ]
    out += ["Noise levels:", ""] + [f"- `{lv}`: {descriptions.get(lv, '')}" for lv in levels] + [""]
    for condition in conditions:
        out += [
            f"## {condition_label(condition)}",
            "",
            "| agent | " + " | ".join(levels) + " |",
            "|---|" + "---|" * len(levels),
        ]
        best = {}
        for lv in levels:
            here = [cell[(lv, condition, a)] for a in agents if (lv, condition, a) in cell]
            best[lv] = min(here, key=lambda r: r["distance_auc"])["agent"] if here else None
        for a in agents:
            cells = []
            for lv in levels:
                r = cell.get((lv, condition, a))
                text = "" if r is None else f"{r['distance_auc']:.3f} +- {r['std']:.3f}"
                cells.append(f"**{text}**" if r is not None and best[lv] == a else text)
            if any(cells):
                out.append(f"| {agent_label(a)} | " + " | ".join(cells) + " |")
        out.append("")
    out += [
        "## Best agent per noise level",
        "",
        "| level | "
        + " | ".join(condition_label(c) for c in conditions)
        + " | INQUIRE, mean over conditions | INQUIRE per-type betas, mean over conditions |",
        "|---|" + "---|" * (len(conditions) + 2),
    ]
    for lv in levels:
        cells = []
        for c in conditions:
            here = [cell[(lv, c, a)] for a in agents if (lv, c, a) in cell]
            low = min((r["distance_auc"] for r in here), default=None)
            tied = [agent_label(r["agent"]) for r in here if low is not None and r["distance_auc"] <= low + 1e-9]
            cells.append("" if low is None else f"{' = '.join(tied)} ({low:.3f})")
        means = []
        for a in TYPE_MIX_AGENTS:
            vals = [cell[(lv, c, a)]["distance_auc"] for c in conditions if (lv, c, a) in cell]
            means.append(f"{np.mean(vals):.3f}" if vals else "")
        out.append(f"| {lv} | " + " | ".join(cells + means) + " |")
    return "\n".join(out + [""] + _paired_markdown(paired)).rstrip("\n") + "\n"


def _type_mix_markdown(rows: list[dict], levels: Sequence[str]) -> str:
    out = ["# Type mix: fraction of queries 1..K asking each type", ""]
    keys = list(dict.fromkeys((r["condition"], r["agent"]) for r in rows))
    cell = {(r["level"], r["condition"], r["agent"], r["type"]): r["fraction"] for r in rows}
    for condition, agent in keys:
        out += [
            f"## {condition_label(condition)}, {agent_label(agent)}",
            "",
            "| type | " + " | ".join(levels) + " |",
            "|---|" + "---|" * len(levels),
        ]
        for t in TYPES:
            vals = [cell.get((lv, condition, agent, t)) for lv in levels]
            if all(v is None or v == 0 or math.isnan(v) for v in vals):
                continue
            out.append(f"| {t} | " + " | ".join("" if v is None or math.isnan(v) else f"{v:.2f}" for v in vals) + " |")
        out.append("")
    return "\n".join(out)


def _auc_figure(rows: list[dict], levels: Sequence[str], path: Path) -> Path:
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    fig = new_figure((4.2 * len(conditions) + 0.6, 4.4))
    axes = fig.subplots(1, len(conditions), squeeze=False)[0]
    x = np.arange(len(levels))
    cell = {(r["level"], r["condition"], r["agent"]): r for r in rows}
    for ax, condition in zip(axes, conditions):
        for k, agent in enumerate(agents):
            pts = [(i, cell[(lv, condition, agent)]) for i, lv in enumerate(levels) if (lv, condition, agent) in cell]
            if not pts:
                continue
            xs = np.array([i for i, _ in pts]) + (k - len(agents) / 2) * 0.04
            ys = np.array([r["distance_auc"] for _, r in pts])
            err = np.array([r["std"] / math.sqrt(r["runs"]) for _, r in pts])
            ax.errorbar(
                xs,
                ys,
                yerr=err,
                marker="o",
                ms=4,
                lw=2.2 if agent.startswith("inquire") else 1.2,
                color=agent_color(agent),
                label=agent_label(agent),
                capsize=2,
            )
        ax.set_xticks(x, levels, rotation=30, ha="right", fontsize=8)
        ax.set_title(condition_label(condition), fontsize=10)
        ax.set_ylabel("distance AUC (lower is better)")
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside lower center", ncol=min(4, len(labels)), fontsize=8)
    n = sorted({r["runs"] for r in rows})
    titled(
        fig,
        "Distance AUC against teacher noise",
        f"Mean over {'/'.join(map(str, n))} runs, bars +-1 standard error; noise: the error-rate teacher.",
    )
    return save(fig, path)


def _type_mix_figure(rows: list[dict], levels: Sequence[str], path: Path) -> Path:
    from matplotlib import colormaps

    keys = list(dict.fromkeys((r["condition"], r["agent"]) for r in rows))
    cell = {(r["level"], r["condition"], r["agent"], r["type"]): r["fraction"] for r in rows}
    conditions = list(dict.fromkeys(c for c, _ in keys))
    agents = [a for a in TYPE_MIX_AGENTS if any(a == b for _, b in keys)]
    fig = new_figure((3.6 * len(conditions) + 1.6, 2.6 * len(agents) + 1.6))
    grid = fig.subplots(len(agents), len(conditions), squeeze=False)
    cmap = colormaps["viridis"].with_extremes(bad="#dddddd")
    image = None
    for i, agent in enumerate(agents):
        for j, condition in enumerate(conditions):
            ax = grid[i, j]
            frac = np.array([[cell.get((lv, condition, agent, t), math.nan) for lv in levels] for t in TYPES])
            image = ax.imshow(
                np.ma.masked_invalid(frac), cmap=cmap, vmin=0, vmax=1, aspect="auto", interpolation="nearest"
            )
            for (a, b), v in np.ndenumerate(frac):
                if not math.isnan(v):
                    ax.text(b, a, f"{v:.2f}", ha="center", va="center", fontsize=7, color="w" if v < 0.6 else "k")
            ax.set_yticks(range(len(TYPES)), TYPES, fontsize=8)
            ax.set_xticks(range(len(levels)), levels, rotation=30, ha="right", fontsize=7)
            ax.set_title(f"{condition_label(condition)}\n{agent_label(agent)}", fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=grid.ravel().tolist(), shrink=0.8).set_label("fraction of queries")
    titled(
        fig,
        "Interaction types INQUIRE asks as the teacher's noise grows",
        "Colour: the fraction of queries 1..K (all runs) that asked the type; grey: no agent asked that type "
        "in that condition (parameter estimation offers no demonstrations).",
    )
    return save(fig, path)


def write_robustness_report(
    folder, records: Mapping[str, Sequence[Mapping]], descriptions: Mapping[str, str] = {}, *, figures: bool = True
) -> dict:
    """The study's tables and figures (see the module docstring) into ``folder``; returns
    ``{"rows", "type_mix", "markdown", "figures"}``."""
    path = Path(folder)
    levels = list(records)
    rows = auc_by_level(records)
    mix = type_mix(records)
    paired = paired_difference(records)
    md = _markdown(rows, levels, descriptions, paired)
    atomic_write_text(path / "auc.csv", csv_text(rows, ["level", "condition", "agent", "distance_auc", "std", "runs"]))
    atomic_write_text(path / "auc.md", md)
    atomic_write_text(
        path / "paired.csv", csv_text(paired, ["level", "difference", "se", "runs", "ahead", "behind", "equal"])
    )
    atomic_write_text(path / "type_mix.csv", csv_text(mix, ["level", "condition", "agent", "type", "fraction"]))
    atomic_write_text(path / "type_mix.md", _type_mix_markdown(mix, levels))
    paths = []
    if figures:
        (path / "figures").mkdir(parents=True, exist_ok=True)
        paths = [
            _auc_figure(rows, levels, path / "figures" / "auc_vs_noise.png"),
            _type_mix_figure(mix, levels, path / "figures" / "type_mix.png"),
        ]
    return {"rows": rows, "paired": paired, "type_mix": mix, "markdown": md, "figures": paths}
