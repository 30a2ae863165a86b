"""The state-selection study's own table and figure, for records of agents that choose their
query state (``state_index`` in their records; :mod:`inquire_opt.learning.states`).

:func:`write_states_report` (called by :func:`inquire_opt.reporting.report.write_report`
whenever the records hold such agents) writes

    states.md              per condition: distance AUC of each INQUIRE family (unweighted,
                           cost-weighted) by the number of candidate states S, the change from
                           S = 1, the best single-type agent, and the selection's seconds per
                           query by S (from the units' clocks)
    figures/states.png     per condition: the domain's description of the state chosen at each
                           query (e.g. the linear system's distance of x0 to the goal) against
                           the mean over the candidates it was offered (also PDF, SVG)

An agent's family is the agent whose random streams it shares (``inquire-s4`` ->
``inquire``); its S is the number of candidates in its records (1 for the family itself).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from inquire_opt._io import atomic_write_text
from inquire_opt.errors import UnknownNameError
from inquire_opt.learning.agents import agent_spec
from inquire_opt.reporting.style import agent_color, agent_label, condition_label, new_figure, save, titled
from inquire_opt.reporting.tables import auc_by_condition

if TYPE_CHECKING:
    from matplotlib.artist import Artist

__all__ = ["write_states_report", "state_families", "chooses_states", "state_descriptions"]


def _number(value) -> float | None:
    if value is None or value == "":
        return None
    number = float(value)
    return None if math.isnan(number) else number


def chooses_states(records: Sequence[Mapping]) -> bool:
    """Whether any record is of an agent that chose its query state."""
    return any(_number(r.get("state_index")) is not None for r in records)


def _family(agent: str) -> str:
    try:
        return agent_spec(agent).stream or agent
    except UnknownNameError:  # a plugin agent no longer installed: its own family
        return agent


def state_families(records: Sequence[Mapping]) -> dict[str, dict[int, str]]:
    """family agent -> {S: agent} over the agents that choose states and their families."""
    sizes: dict[str, int] = {}
    for r in records:
        s = _number(r.get("state_candidates"))
        if s is not None:
            sizes[r["agent"]] = max(sizes.get(r["agent"], 1), int(s))
    families: dict[str, dict[int, str]] = defaultdict(dict)
    agents = {r["agent"] for r in records}
    for agent, s in sizes.items():
        family = _family(agent)
        families[family][s] = agent
        if family in agents:
            families[family].setdefault(1, family)
    return {f: dict(sorted(by_s.items())) for f, by_s in families.items()}


def state_descriptions(configs: Mapping[str, Mapping] | None) -> dict[str, str]:
    """condition -> what its domain's :meth:`~inquire_opt.core.domain.Domain.describe_state` measures."""
    from inquire_opt.core.domain import DOMAINS

    out = {}
    for condition, config in dict(configs or {}).items():
        try:
            out[condition] = DOMAINS.get(config.get("domain", "")).state_description
        except (UnknownNameError, AttributeError):
            continue
    return out


def _per_query(timings: Sequence[Mapping], column: str, queries: Mapping[str, int]) -> dict[tuple[str, str], float]:
    """(condition, agent) -> the mean of the units' ``column`` seconds per query (``queries``:
    condition -> K)."""
    total: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0.0, 0.0])
    for t in timings:
        seconds, k = _number(t.get(column)), queries.get(t.get("condition", ""))
        if seconds is None or not k:
            continue
        cell = total[(t.get("condition", ""), t["agent"])]
        cell[0] += seconds
        cell[1] += k
    return {key: s / n for key, (s, n) in total.items() if n}


def _unit(r: Mapping) -> tuple[str, str]:
    """A record's learning run: (task, run), as strings (records read from CSV hold strings)."""
    return str(r.get("task", "")), str(r.get("run", ""))


def _runs(records: Sequence[Mapping]) -> dict[tuple[str, str], frozenset]:
    """(condition, agent) -> its learning runs (:func:`_unit`)."""
    out: dict[tuple[str, str], set] = defaultdict(set)
    for r in records:
        out[(r.get("condition", ""), r["agent"])].add(_unit(r))
    return {key: frozenset(v) for key, v in out.items()}


def _distance_auc(records: Sequence[Mapping], condition: str, agent: str, runs: frozenset) -> float | None:
    """The distance AUC of ``agent`` in ``condition`` over ``runs`` only."""
    subset = [r for r in records if r.get("condition", "") == condition and r["agent"] == agent and _unit(r) in runs]
    return auc_by_condition(subset)[condition][agent].get("distance") if subset else None


#: the table's title and what its cells say
_STATES_INTRO = (
    "# Choosing the query state: distance AUC by the number of candidate states S",
    "",
    "Distance AUC (the sum over queries 0..K of the mean distance to w*; lower is better). "
    "In parentheses: the change from S = 1. Seconds: the selection's mean time per query "
    "(the state-choosing agent's S selections and gains) + the time of drawing and describing the S - 1 "
    "extra candidates' sample sets (shared by the run's agents in one worker, so the first agent of a run "
    "pays it), from the units' clocks. A cell with fewer runs than S = 1 compares with S = 1 on the same runs.",
    "",
)


def states_markdown(records: Sequence[Mapping], timings: Sequence[Mapping] = ()) -> str:
    """The study's table.  An S whose agent ran fewer runs than its family's S = 1 agent is
    compared on the runs both have (the change in parentheses is paired, and says how many)."""
    runs = _runs(records)
    families = state_families(records)
    sizes = sorted({s for by_s in families.values() for s in by_s})
    queries = _queries_by_condition(records)
    clock = _per_query(timings, "select_seconds", queries)
    sampling = _per_query(timings, "candidate_seconds", queries)
    head = " | ".join(f"S = {s}" for s in sizes)
    lines = [
        *_STATES_INTRO,
        f"| condition | agent | {head} | best single type | " + " | ".join(f"s/query S = {s}" for s in sizes) + " |",
        "|---|---|" + "---:|" * (2 * len(sizes) + 1),
    ]
    for condition, table in auc_by_condition(records).items():
        auc = {agent: cells.get("distance") for agent, cells in table.items()}
        single = _best_single_type(auc)
        for family, by_s in families.items():
            cells = [_auc_cell(records, runs, condition, by_s, s, auc) for s in sizes]
            if not any(cells):
                continue
            times = [_seconds_cell(clock, sampling, condition, by_s.get(s)) for s in sizes]
            lines.append(
                f"| {condition_label(condition)} | {agent_label(family)} | "
                + " | ".join(cells)
                + f" | {single} | "
                + " | ".join(times)
                + " |"
            )
    return "\n".join(lines) + "\n"


def _queries_by_condition(records: Sequence[Mapping]) -> dict[str, int]:
    """condition -> K, the largest query index of its records."""
    queries: dict[str, int] = defaultdict(int)
    for r in records:
        queries[r.get("condition", "")] = max(queries[r.get("condition", "")], int(float(r["query"])))
    return queries


def _best_single_type(auc: Mapping[str, float | None]) -> str:
    """``"AGENT: AUC"`` of the single-type agent (``*-only``) with the lowest distance AUC, or ``""``."""
    singles = {a: v for a, v in auc.items() if v is not None and a.endswith("-only")}
    if not singles:
        return ""
    best = min(singles, key=lambda a: singles[a])
    return f"{best}: {singles[best]:.2f}" if best else ""


def _auc_cell(
    records: Sequence[Mapping],
    runs: Mapping[tuple[str, str], frozenset],
    condition: str,
    by_s: Mapping[int, str],
    s: int,
    auc: Mapping[str, float | None],
) -> str:
    """The distance AUC of the family's agent with S candidates (``by_s``: S -> agent) and, for
    S > 1, its change from S = 1: paired on the runs both have when it ran fewer; ``""`` without one."""
    agent = by_s.get(s)
    value = auc.get(agent) if agent else None
    if value is None:
        return ""
    base = auc.get(by_s.get(1, ""))
    if base is None or s == 1:
        return f"{value:.2f}"
    own, full = runs.get((condition, agent or ""), frozenset()), runs.get((condition, by_s.get(1, "")))
    if full is not None and own != full and own & full:
        common = own & full
        paired = _distance_auc(records, condition, agent or "", common)
        before = _distance_auc(records, condition, by_s[1], common)
        if paired is not None and before is not None:
            return (
                f"{value:.2f} ({len(own)} runs; {paired - before:+.2f} from S = 1's {before:.2f} "
                f"on the same {len(common)})"
            )
    return f"{value:.2f} ({value - base:+.2f})"


def _seconds_cell(
    clock: Mapping[tuple[str, str], float], sampling: Mapping[tuple[str, str], float], condition: str, agent: str | None
) -> str:
    """The selection's seconds per query of ``agent`` in ``condition`` and, after a ``+``, those of
    drawing the extra candidates' sample sets; ``""`` without a clock."""
    seconds = clock.get((condition, agent)) if agent else None
    drawn = sampling.get((condition, agent)) if agent else None
    return "" if seconds is None else f"{seconds:.2f}" + ("" if drawn is None else f" + {drawn:.2f}")


def states_figure(records: Sequence[Mapping], descriptions: Mapping[str, str] | None = None):
    """Per condition: the chosen state's description by query, against the candidates' mean."""
    by: dict[str, dict[str, dict[int, list]]] = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    for r in records:
        chosen, offered = _number(r.get("state_summary")), _number(r.get("state_summary_mean"))
        if chosen is None or offered is None:
            continue
        by[r.get("condition", "")][r["agent"]][int(float(r["query"]))].append((chosen, offered))
    conditions = list(by)
    fig = new_figure((4.2 * max(1, len(conditions)), 3.9))
    axes = fig.subplots(1, max(1, len(conditions)), squeeze=False)[0]
    handles: dict[str, Artist] = {}
    for ax, condition in zip(axes, conditions):
        offered_all: dict[int, list] = defaultdict(list)
        for agent, per_query in by[condition].items():
            ks = sorted(per_query)
            means = [np.mean([c for c, _ in per_query[k]]) for k in ks]
            (line,) = ax.plot(ks, means, color=agent_color(agent), marker=".", label=agent_label(agent))
            handles.setdefault(agent_label(agent), line)
            for k in ks:
                offered_all[k] += [o for _, o in per_query[k]]
        ks = sorted(offered_all)
        (line,) = ax.plot(
            ks,
            [np.mean(offered_all[k]) for k in ks],
            color="#7f7f7f",
            linestyle=":",
            label="mean over the candidates offered",
        )
        handles.setdefault(line.get_label(), line)
        ax.set_title(condition_label(condition), fontsize=9)
        ax.set_xlabel("query")
        ax.set_ylabel((descriptions or {}).get(condition, "state description"), fontsize=8)
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="outside lower center",
        ncol=min(5, len(handles)),
        fontsize=7,
        frameon=False,
    )
    titled(
        fig,
        "The states INQUIRE chooses to query from",
        "Mean over runs of the domain's description of the chosen state (solid), and of all the candidates "
        "the state-choosing agents were offered at that query (dotted).",
    )
    return fig


def write_states_report(
    folder: str | Path,
    records: Sequence[Mapping],
    timings: Sequence[Mapping] = (),
    *,
    figures: bool = True,
    descriptions: Mapping[str, str] | None = None,
) -> list[Path]:
    """``states.md`` and (with ``figures``) ``figures/states.{png,pdf,svg}`` in ``folder``;
    ``descriptions``: condition -> what its states' description measures (the figure's axis)."""
    path = Path(folder)
    atomic_write_text(path / "states.md", states_markdown(records, timings))
    written = [path / "states.md"]
    if figures:
        (path / "figures").mkdir(parents=True, exist_ok=True)
        written.append(save(states_figure(records, descriptions), path / "figures" / "states.png", also=("pdf", "svg")))
    return written
