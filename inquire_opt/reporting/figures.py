"""The paper's figures from campaign records.

- :func:`plot_metric_curves`: distance or performance by query index, mean over
  tasks and runs with a +-1 standard deviation band (Figs. 2-3, left/middle);
- :func:`plot_cost_curves`: distance as a step function of cumulative cost
  (Figs. 2-3, right), the same step function that :func:`curves.cost_auc`
  sums;
- :func:`heatmaps.plot_interaction_heatmaps`: which interaction type INQUIRE
  asks at each query (Fig. 1), unweighted and cost-weighted;
- :func:`write_figures`: all four into one folder.

Records are dicts, one per (condition, agent, task, run, query), as written by a
campaign and possibly read back from CSV (so every value may be a string).  The
curves are :mod:`inquire_opt.reporting.curves`' (means and population standard
deviations, ddof=0, over the (task, run) units), the panel order
:mod:`inquire_opt.reporting.ordering`'s and the look
:mod:`inquire_opt.reporting.style`'s (Agg canvas, never pyplot).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from inquire_opt.errors import ConfigurationError
from inquire_opt.reporting.curves import (
    COST_AUC_MAX,
    check_max_cost,
    check_records,
    cost_steps,
    describe,
    mean_std,
    query_matrix,
    units,
)
from inquire_opt.reporting.heatmaps import plot_interaction_heatmaps
from inquire_opt.reporting.ordering import select
from inquire_opt.reporting.style import agent_color, band, curve_figure, metric_label, save, shared_legend

__all__ = [
    "plot_metric_curves",
    "plot_cost_curves",
    "plot_estimate_curves",
    "plot_interaction_heatmaps",
    "write_figures",
]


def _panels(by_key, conditions, agents, draw, *, xlabel: str, ylabel: str, title: str, xlim=None) -> Figure:
    """One subplot per condition, ``draw(ax, unit_map, condition, agent)`` for every agent that
    has records there, then the shared axes labels, grid, legend and title."""
    conds, ags = select(by_key, conditions, agents)
    fig, axes = curve_figure(len(conds))
    for ax, cond in zip(axes, conds):
        for agent in ags:
            if (cond, agent) in by_key:
                draw(ax, by_key[(cond, agent)], cond, agent)
        ax.set_title(cond)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if xlim is None:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        else:
            ax.set_xlim(*xlim)
        ax.grid(alpha=0.3)
    shared_legend(fig, axes, ags)
    fig.suptitle(title)
    return fig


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

    def draw(ax, unit_map, cond, agent):
        mean, std, _ = mean_std(query_matrix(unit_map, metric))
        band(ax, np.arange(mean.size), mean, std, agent)

    label = metric_label(metric)
    fig = _panels(units(records, (metric,)), conditions, agents, draw, xlabel="queries", ylabel=label,
                  title=title if title is not None else f"{label} by query (mean \u00b1 1 std)")
    return save(fig, path)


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
    max_cost = check_max_cost(max_cost)
    grid = np.arange(max_cost + 1)

    def draw(ax, unit_map, cond, agent):
        mean, std, _ = mean_std(cost_steps(unit_map, max_cost, describe(cond, agent)))
        band(ax, grid, mean, std, agent, step=True)

    fig = _panels(units(records, ("cumulative_cost", "distance")), conditions, agents, draw,
                  xlabel="cumulative cost", ylabel=metric_label("distance"), xlim=(0, max(max_cost, 1)),
                  title=title if title is not None else "distance to w* by cumulative cost (mean \u00b1 1 std)")
    return save(fig, path)


def plot_estimate_curves(
    records: Sequence[Mapping],
    path,
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    title: str | None = None,
) -> Path:
    """One subplot per condition: the mean distance to w* of the two estimates every record
    carries, the paper's mean of the belief samples (solid) and the converged maximum-likelihood
    fit (dashed), by query index, per agent."""

    def draw(ax, unit_map, cond, agent):
        for key, style in (("distance_mean", "-"), ("distance_fit", "--")):
            mean, _, _ = mean_std(query_matrix(unit_map, key))
            ax.plot(np.arange(mean.size), mean, style, color=agent_color(agent), lw=1.4,
                    label=agent if style == "-" else None)

    fig = _panels(units(records, ("distance_mean", "distance_fit")), conditions, agents, draw, xlabel="queries",
                  ylabel=metric_label("distance"),
                  title=title if title is not None else "mean of the samples (solid), fit (dashed)")
    return save(fig, path)


def write_figures(records: Sequence[Mapping], folder) -> list[Path]:
    """Write distance.png, performance.png, cost.png and interaction_types.png into ``folder``,
    and estimates.png when the records carry both estimates' distances."""
    records = check_records(records, ("interaction", "cost", "cumulative_cost", "distance", "performance"))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [
        plot_metric_curves(records, "distance", folder / "distance.png"),
        plot_metric_curves(records, "performance", folder / "performance.png"),
        plot_cost_curves(records, folder / "cost.png"),
        plot_interaction_heatmaps(records, folder / "interaction_types.png"),
    ]
    if records and all(str(records[0].get(k, "")) != "" for k in ("distance_mean", "distance_fit")):
        paths.append(plot_estimate_curves(records, folder / "estimates.png"))
    return paths
