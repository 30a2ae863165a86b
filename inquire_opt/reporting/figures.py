"""The paper's figures from campaign records.

- :func:`plot_metric_curves`: distance or performance by query index, mean over
  tasks and runs with a +-1 standard deviation band (Figs. 2-3, left/middle);
- :func:`plot_cost_curves`: distance as a step function of cumulative cost
  (Figs. 2-3, right), the same step function that :func:`evaluation.cost_auc`
  sums;
- :func:`plot_interaction_heatmaps`: which interaction type INQUIRE asks at
  each query (Fig. 1), unweighted and cost-weighted;
- :func:`write_figures`: all four into one folder.

Records are dicts, one per (condition, agent, task, run, query), as written by a
campaign and possibly read back from CSV (so every value may be a string).
The module draws on :class:`matplotlib.figure.Figure` with the Agg canvas and
never touches pyplot, so it leaves the user's backend and global state alone.
Standard deviations are population ones (ddof=0) over the (task, run) units.
"""

from __future__ import annotations

import math
import os
import tempfile
import zlib
from collections import defaultdict
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from inquire_opt.paper import PAPER_AGENTS
from inquire_opt.errors import ConfigurationError
from inquire_opt.reporting.curves import COST_AUC_MAX

__all__ = [
    "INTERACTION_TYPES",
    "agent_color",
    "order_conditions",
    "order_agents",
    "metric_curves",
    "cost_curve",
    "interaction_fractions",
    "plot_metric_curves",
    "plot_cost_curves",
    "plot_interaction_heatmaps",
    "write_figures",
]

INTERACTION_TYPES = ("demonstration", "preference", "correction", "binary")

DPI = 120
_PANEL_W, _PANEL_H = 4.0, 3.0  # inches per curve subplot
_MAX_COLS = 4

_AGENT_ORDER = PAPER_AGENTS
# tab10, fixed per agent so every figure agrees.
_PALETTE = {
    "inquire": "#1f77b4",
    "inquire-weighted": "#17becf",
    "dempref": "#ff7f0e",
    "demo-only": "#2ca02c",
    "preferences-only": "#d62728",
    "corrections-only": "#9467bd",
    "binary-only": "#8c564b",
}
_FALLBACK = ("#e377c2", "#7f7f7f", "#bcbd22", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173")

_DOMAIN_ORDER = ("parameter_estimation", "lds", "lander", "pizza")
_VARIANT_ORDER = {"": 0, "changing": 1, "static": 2}

_METRIC_LABELS = {"distance": "distance to w*", "performance": "performance"}
_WEIGHTING_LABELS = {"inquire": "unweighted", "inquire-weighted": "cost-weighted"}

_BASE_KEYS = ("condition", "agent", "task", "run", "query")


# ----------------------------------------------------------------- ordering, colours


def agent_color(agent: str) -> str:
    """The agent's fixed colour; unknown names get a stable (crc32-keyed) fallback."""
    if agent in _PALETTE:
        return _PALETTE[agent]
    return _FALLBACK[zlib.crc32(agent.encode("utf-8")) % len(_FALLBACK)]


def _condition_key(condition: str) -> tuple:
    domain, variant = condition, ""
    for v in ("changing", "static"):
        if condition.endswith("_" + v):
            domain, variant = condition[: -len(v) - 1], v
    rank = _DOMAIN_ORDER.index(domain) if domain in _DOMAIN_ORDER else len(_DOMAIN_ORDER)
    return (rank, domain, _VARIANT_ORDER.get(variant, 3), condition)


def order_conditions(conditions: Iterable[str]) -> list[str]:
    """parameter_estimation first, then each domain changing-state then static-state."""
    return sorted(set(conditions), key=_condition_key)


def order_agents(agents: Iterable[str]) -> list[str]:
    """INQUIRE variants, DemPref, the single-type agents, then any others by name."""
    known = {a: i for i, a in enumerate(_AGENT_ORDER)}
    return sorted(set(agents), key=lambda a: (known.get(a, len(known)), a))


# ----------------------------------------------------------------- record parsing


def _float(value, key: str, index: int) -> float:
    if value is None or (isinstance(value, str) and value.strip() == ""):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"record {index}: {key}={value!r} is not a number") from None


def _query(value, index: int) -> int:
    q = _float(value, "query", index)
    if not math.isfinite(q) or q != int(q) or q < 0:
        raise ConfigurationError(f"record {index}: query={value!r} is not a non-negative integer")
    return int(q)


def _ident(value) -> str:
    """Task/run identifiers: 1, 1.0 and "1" name the same unit."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return str(value).strip()


def _check(records, keys: Sequence[str]) -> list[Mapping]:
    if records is None:
        raise ConfigurationError("no records to plot (got None)")
    records = list(records)
    if not records:
        raise ConfigurationError("no records to plot: the record list is empty")
    need = tuple(dict.fromkeys((*_BASE_KEYS, *keys)))
    for i, r in enumerate(records):
        if not isinstance(r, Mapping):
            raise ConfigurationError(f"record {i} is a {type(r).__name__}, not a mapping")
        missing = [k for k in need if k not in r]
        if missing:
            raise ConfigurationError(
                f"record {i} lacks key(s) {missing}; figures need {list(need)} (have {sorted(map(str, r))})"
            )
    return records


def _units(records: Sequence[Mapping], keys: Sequence[str]) -> dict[tuple[str, str], dict[tuple[str, str], dict[int, dict]]]:
    """(condition, agent) -> (task, run) -> query -> {key: parsed value}."""
    records = _check(records, keys)
    out: dict = defaultdict(lambda: defaultdict(dict))
    for i, r in enumerate(records):
        q = _query(r["query"], i)
        unit = out[(str(r["condition"]), str(r["agent"]))][(_ident(r["task"]), _ident(r["run"]))]
        if q in unit:
            raise ConfigurationError(
                f"record {i}: duplicate record for condition={r['condition']!r} agent={r['agent']!r} "
                f"task={r['task']!r} run={r['run']!r} query={q} (records from two campaigns mixed?)"
            )
        row = {}
        for k in keys:
            if k == "interaction":
                v = r[k]
                row[k] = "" if v is None else str(v).strip()
            else:
                row[k] = _float(r[k], k, i)
        unit[q] = row
    return out


def _select(
    units: Mapping[tuple[str, str], object],
    conditions: Sequence[str] | None,
    agents: Sequence[str] | None,
    *,
    require_agents: bool = True,
) -> tuple[list[str], list[str]]:
    have_c = order_conditions(c for c, _ in units)
    have_a = order_agents(a for _, a in units)
    if conditions is None:
        conds = have_c
    else:
        conds = list(dict.fromkeys(conditions))
        unknown = [c for c in conds if c not in have_c]
        if unknown:
            raise ConfigurationError(f"condition(s) {unknown} not in the records; have {have_c}")
    if agents is None:
        ags = have_a
    else:
        ags = list(dict.fromkeys(agents))
        unknown = [a for a in ags if a not in have_a]
        if unknown and require_agents:
            raise ConfigurationError(f"agent(s) {unknown} not in the records; have {have_a}")
        ags = [a for a in ags if a in have_a]
    return conds, ags


# ----------------------------------------------------------------- computations


def _matrix(unit_map: Mapping[tuple, Mapping[int, Mapping]], key: str, k: int | None = None) -> np.ndarray:
    """(units, K + 1) array of ``key`` by query index, NaN where a unit lacks a query."""
    if k is None:
        k = max(max(u) for u in unit_map.values())
    return np.array([[u[i][key] if i in u else math.nan for i in range(k + 1)] for u in unit_map.values()])


def _mean_std(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Column mean and population std ignoring NaN, without empty-slice warnings."""
    valid = np.isfinite(x)
    n = valid.sum(axis=0)
    filled = np.where(valid, x, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, filled.sum(axis=0) / np.maximum(n, 1), math.nan)
        dev = np.where(valid, x - mean, 0.0)
        std = np.where(n > 0, np.sqrt((dev**2).sum(axis=0) / np.maximum(n, 1)), math.nan)
    return mean, std, n


def metric_curves(records: Sequence[Mapping], metric: str) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """(condition, agent) -> (mean, std) over (task, run) units of ``metric`` at queries 0..K."""
    units = _units(records, (metric,))
    out = {}
    for key, unit_map in units.items():
        mean, std, _ = _mean_std(_matrix(unit_map, metric))
        out[key] = (mean, std)
    return out


def _cost_steps(unit_map: Mapping[tuple, Mapping[int, Mapping]], max_cost: int, where: str) -> np.ndarray:
    """(units, max_cost + 1): each unit's distance after its last query with cumulative cost <= c."""
    grid = np.arange(max_cost + 1)
    steps = np.empty((len(unit_map), grid.size))
    for u, (ident, unit) in enumerate(unit_map.items()):
        qs = sorted(unit)
        cost = np.array([unit[q]["cumulative_cost"] for q in qs])
        dist = np.array([unit[q]["distance"] for q in qs])
        if not np.all(np.isfinite(cost)):
            raise ConfigurationError(f"{where} task/run {ident}: cumulative_cost is missing or not finite")
        if np.any(np.diff(cost) < 0):
            raise ConfigurationError(f"{where} task/run {ident}: cumulative_cost decreases with query index: {cost}")
        idx = np.searchsorted(cost, grid, side="right") - 1
        steps[u] = dist[np.maximum(idx, 0)]
    return steps


def cost_curve(records: Sequence[Mapping], max_cost: int = COST_AUC_MAX) -> np.ndarray:
    """Mean over (task, run) of distance as a step function of cumulative cost, at c = 0..max_cost.

    ``records`` must hold one agent in one condition. The value at cost c is the
    distance after the last query whose cumulative cost is <= c (as in
    :func:`evaluation.cost_auc`, whose value is this curve's sum)."""
    max_cost = _max_cost(max_cost)
    units = _units(records, ("cumulative_cost", "distance"))
    if len(units) != 1:
        raise ConfigurationError(
            f"cost_curve needs the records of one (condition, agent); got {sorted(units)}: filter them first"
        )
    ((cond, agent), unit_map), = units.items()
    mean, _, _ = _mean_std(_cost_steps(unit_map, max_cost, f"condition={cond!r} agent={agent!r}"))
    return mean


def _max_cost(max_cost) -> int:
    if isinstance(max_cost, bool) or not isinstance(max_cost, (int, np.integer)) or max_cost < 0:
        raise ConfigurationError(f"max_cost must be an integer >= 0, got {max_cost!r}")
    return int(max_cost)


def _type_order(types: Iterable[str]) -> tuple[str, ...]:
    types = set(types) - {""}
    known = [t for t in INTERACTION_TYPES if t in types]
    return tuple(known + sorted(types - set(known)))


def _fractions(unit_map, types: Sequence[str]) -> np.ndarray:
    k = max(max(u) for u in unit_map.values())
    out = np.full((len(types), k), math.nan)
    for q in range(1, k + 1):
        asked = [u[q]["interaction"] for u in unit_map.values() if q in u]
        if asked:
            for j, t in enumerate(types):
                out[j, q - 1] = sum(a == t for a in asked) / len(asked)
    return out


def interaction_fractions(
    records: Sequence[Mapping], agent: str, condition: str, types: Sequence[str] | None = None
) -> tuple[tuple[str, ...], np.ndarray]:
    """Fraction of (task, run) units of ``agent`` in ``condition`` that asked each type at each query.

    Returns ``(types, array)`` with ``array[j, q - 1]`` for query q = 1..K; the
    denominator is the number of units that reached query q (NaN if none).
    ``types`` defaults to the interaction types that occur in ``condition`` for
    any agent in ``records``, in the order demonstration, preference,
    correction, binary (then any others by name)."""
    units = _units(records, ("interaction",))
    if (condition, agent) not in units:
        have = sorted(units)
        raise ConfigurationError(f"no records for agent={agent!r} in condition={condition!r}; have {have}")
    if types is None:
        types = _condition_types(units, condition)
    types = tuple(types)
    return types, _fractions(units[(condition, agent)], types)


def _condition_types(units, condition: str) -> tuple[str, ...]:
    return _type_order(
        row["interaction"]
        for (c, _), unit_map in units.items()
        if c == condition
        for unit in unit_map.values()
        for q, row in unit.items()
        if q > 0
    )


# ----------------------------------------------------------------- drawing helpers


def _grid(n: int) -> tuple[int, int]:
    ncols = min(n, _MAX_COLS)
    return math.ceil(n / ncols), ncols


def _curve_figure(n_panels: int) -> tuple[Figure, list]:
    nrows, ncols = _grid(n_panels)
    fig = Figure(figsize=(_PANEL_W * ncols, _PANEL_H * nrows + 0.9), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel().tolist()
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig, axes[:n_panels]


def _shared_legend(fig: Figure, axes: Sequence, agents: Sequence[str]) -> None:
    handles = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    labels = [a for a in agents if a in handles]
    if labels:
        fig.legend(
            [handles[a] for a in labels], labels, loc="outside lower center", ncols=min(len(labels), 7), frameon=False
        )


def _save(fig: Figure, path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temp file in the same folder, then os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format="png", dpi=DPI)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _band(ax, x, mean, std, agent: str, step: bool = False) -> None:
    color = agent_color(agent)
    kw = {"where": "post"} if step else {}
    if step:
        ax.step(x, mean, color=color, label=agent, linewidth=1.6, **kw)
    else:
        ax.plot(x, mean, color=color, label=agent, linewidth=1.6, marker="o", markersize=2.5)
    ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.18, linewidth=0, step="post" if step else None)


# ----------------------------------------------------------------- figures


def plot_metric_curves(
    records: Sequence[Mapping],
    metric: str,
    path,
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """One subplot per condition: mean +-1 std over (task, run) of ``metric`` by query index, per agent."""
    if not isinstance(metric, str) or not metric:
        raise ConfigurationError(f"metric must be a record column name, got {metric!r}")
    units = _units(records, (metric,))
    conds, ags = _select(units, conditions, agents)
    fig, axes = _curve_figure(len(conds))
    for ax, cond in zip(axes, conds):
        for agent in ags:
            if (cond, agent) not in units:
                continue
            mean, std, _ = _mean_std(_matrix(units[(cond, agent)], metric))
            _band(ax, np.arange(mean.size), mean, std, agent)
        ax.set_title(cond)
        ax.set_xlabel("queries")
        ax.set_ylabel(_METRIC_LABELS.get(metric, metric))
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(alpha=0.3)
    _shared_legend(fig, axes, ags)
    fig.suptitle(title if title is not None else f"{_METRIC_LABELS.get(metric, metric)} by query (mean \u00b1 1 std)")
    return _save(fig, path)


def plot_cost_curves(
    records: Sequence[Mapping],
    path,
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    max_cost: int = COST_AUC_MAX,
    title: str | None = None,
) -> Path:
    """One subplot per condition: distance as a step function of cumulative cost at c = 0..max_cost,
    mean +-1 std over (task, run), per agent."""
    max_cost = _max_cost(max_cost)
    units = _units(records, ("cumulative_cost", "distance"))
    conds, ags = _select(units, conditions, agents)
    grid = np.arange(max_cost + 1)
    fig, axes = _curve_figure(len(conds))
    for ax, cond in zip(axes, conds):
        for agent in ags:
            if (cond, agent) not in units:
                continue
            steps = _cost_steps(units[(cond, agent)], max_cost, f"condition={cond!r} agent={agent!r}")
            mean, std, _ = _mean_std(steps)
            _band(ax, grid, mean, std, agent, step=True)
        ax.set_title(cond)
        ax.set_xlabel("cumulative cost")
        ax.set_ylabel(_METRIC_LABELS["distance"])
        ax.set_xlim(0, max(max_cost, 1))
        ax.grid(alpha=0.3)
    _shared_legend(fig, axes, ags)
    fig.suptitle(title if title is not None else "distance to w* by cumulative cost (mean \u00b1 1 std)")
    return _save(fig, path)


def plot_interaction_heatmaps(
    records: Sequence[Mapping],
    path,
    *,
    agents: Sequence[str] = ("inquire", "inquire-weighted"),
    conditions: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """Fig. 1: per agent (rows; absent agents skipped) and condition (columns), the fraction of
    (task, run) units that asked each interaction type at each query 1..K.

    If none of ``agents`` is in the records the figure says so instead of failing,
    so that :func:`write_figures` works for campaigns without INQUIRE agents."""
    units = _units(records, ("interaction",))
    conds, ags = _select(units, conditions, agents, require_agents=False)
    ags = [a for a in ags if any((c, a) in units for c in conds)]
    if not ags:
        fig = Figure(figsize=(6, 2), dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        fig.text(
            0.5, 0.5, f"no records for agent(s) {list(agents)}\nin condition(s) {conds}", ha="center", va="center"
        )
        return _save(fig, path)

    types_by_cond = {c: _condition_types(units, c) for c in conds}
    # conditions wrap after _MAX_COLS columns; each agent gets its own block of rows
    rows_per_agent, ncols = _grid(len(conds))
    n_types = max(2, max(len(t) for t in types_by_cond.values()))
    nrows = len(ags) * rows_per_agent
    fig = Figure(
        figsize=(3.6 * ncols + 1.4, nrows * (0.42 * n_types + 1.3) + 0.6),
        dpi=DPI,
        layout="constrained",
    )
    FigureCanvasAgg(fig)
    grid = fig.subplots(nrows, ncols, squeeze=False)
    cmap = colormaps["viridis"].with_extremes(bad="#dddddd")
    image = None
    used = []
    for i, agent in enumerate(ags):
        label = f"{agent} ({_WEIGHTING_LABELS[agent]})" if agent in _WEIGHTING_LABELS else agent
        block = grid[i * rows_per_agent : (i + 1) * rows_per_agent].ravel()
        for ax in block[len(conds) :]:
            ax.set_visible(False)
        for ax, cond in zip(block, conds):
            used.append(ax)
            types = types_by_cond[cond]
            if (cond, agent) not in units or not types:
                ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes, color="0.4")
                ax.set_xticks([])
                ax.set_yticks([])
            else:
                frac = _fractions(units[(cond, agent)], types)
                k = frac.shape[1]
                image = ax.imshow(
                    np.ma.masked_invalid(frac),
                    cmap=cmap,
                    vmin=0.0,
                    vmax=1.0,
                    aspect="auto",
                    interpolation="nearest",
                    extent=(0.5, k + 0.5, len(types) - 0.5, -0.5),
                )
                ax.set_yticks(range(len(types)), types)
                ax.xaxis.set_major_locator(MaxNLocator(integer=True, nbins=min(k, 10)))
                ax.set_xlim(0.5, k + 0.5)
                ax.set_xlabel("queries")
            ax.set_title(f"{cond}\n{label}", fontsize=9)
    if image is not None:
        cbar = fig.colorbar(image, ax=used, shrink=0.9)
        cbar.set_label("fraction of (task, run) units")
    fig.suptitle(title if title is not None else "interaction type selected per query (unweighted vs cost-weighted)")
    return _save(fig, path)


def write_figures(records: Sequence[Mapping], folder) -> list[Path]:
    """Write distance.png, performance.png, cost.png and interaction_types.png into ``folder``."""
    records = _check(records, ("interaction", "cost", "cumulative_cost", "distance", "performance"))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return [
        plot_metric_curves(records, "distance", folder / "distance.png"),
        plot_metric_curves(records, "performance", folder / "performance.png"),
        plot_cost_curves(records, folder / "cost.png"),
        plot_interaction_heatmaps(records, folder / "interaction_types.png"),
    ]
