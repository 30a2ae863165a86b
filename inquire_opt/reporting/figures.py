"""The paper's figures from campaign records.

- :func:`plot_metric_curves`: distance or performance by query index, the mean over
  (task, run) units with a band (Figs. 2-3, left/middle);
- :func:`plot_cost_curves`: distance as a step function of cumulative cost
  (Figs. 2-3, right), the same step function that :func:`curves.cost_auc`
  sums;
- :func:`heatmaps.plot_interaction_heatmaps`: which interaction type an agent
  asks at each query (Fig. 1), one figure per agent (unweighted, cost-weighted);
- :func:`write_figures`: all of them into one folder, as PNG, PDF and SVG.

Records are dicts, one per (condition, agent, task, run, query), as written by a
campaign and possibly read back from CSV (so every value may be a string).  The
curves are :mod:`inquire_opt.reporting.curves`'; the band is ``band="std"``, +-1
sample standard deviation (ddof=1) over the units, or ``band="sem"``, +-1 standard
error of the mean; every caption states which, and n, the number of units.  The panel
order is :mod:`inquire_opt.reporting.ordering`'s (or the order asked for), names and
look :mod:`inquire_opt.reporting.style`'s (Agg canvas, never pyplot).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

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
from inquire_opt.reporting.heatmaps import HEATMAP_AGENTS, plot_interaction_heatmaps
from inquire_opt.reporting.ordering import select
from inquire_opt.reporting.style import (
    BANDS,
    FORMATS,
    agent_color,
    check_formats,
    condition_label,
    curve_figure,
    metric_label,
    n_text,
    save,
    shared_legend,
    titled,
)
from inquire_opt.reporting.style import band as draw_band

__all__ = [
    "plot_metric_curves",
    "plot_cost_curves",
    "plot_estimate_curves",
    "plot_interaction_heatmaps",
    "write_figures",
    "check_figure_options",
]


def _check_band(band: str) -> tuple[int, bool, str]:
    if band not in BANDS:
        raise ConfigurationError(f"band must be one of {', '.join(BANDS)}, got {band!r}")
    return BANDS[band]


def _panels(
    by_key, conditions, agents, draw, *, xlabel: str, ylabel: str, title: str, caption: str, xlim=None
) -> Figure:
    """One subplot per condition, ``draw(ax, unit_map, condition, agent)`` for every agent that
    has records there, then the shared axes labels, grid, legend, title and caption (with n)."""
    conds, ags = select(by_key, conditions, agents)
    fig, axes = curve_figure(len(conds))
    counts = []
    for ax, cond in zip(axes, conds):
        for agent in ags:
            if (cond, agent) in by_key:
                draw(ax, by_key[(cond, agent)], cond, agent)
                counts.append(len(by_key[(cond, agent)]))
        ax.set_title(condition_label(cond), fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if xlim is None:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        else:
            ax.set_xlim(*xlim)
        ax.grid(alpha=0.3)
    shared_legend(fig, axes, ags)
    titled(fig, title, f"Mean over {n_text(counts)} (tasks x runs) per agent and condition; " + caption)
    return fig


def _band_of(x: np.ndarray, band: str) -> tuple[np.ndarray, np.ndarray]:
    ddof, sem, _ = _check_band(band)
    mean, std, n = mean_std(x, ddof=ddof)
    if sem:
        std = std / np.sqrt(np.maximum(n, 1))
    return mean, std


def plot_metric_curves(
    records: Sequence[Mapping],
    metric: str,
    path,
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    title: str | None = None,
    band: str = "std",
    also: Sequence[str] = (),
) -> Path:
    """One subplot per condition: the mean of ``metric`` over (task, run) by query index, per
    agent, with a band (``band``); written to ``path`` and in the formats ``also`` beside it."""
    if not isinstance(metric, str) or not metric:
        raise ConfigurationError(f"metric must be a record column name, got {metric!r}")
    words = _check_band(band)[2]

    def draw(ax, unit_map, cond, agent):
        mean, spread = _band_of(query_matrix(unit_map, metric), band)
        draw_band(ax, np.arange(mean.size), mean, spread, agent)

    label = metric_label(metric)
    fig = _panels(
        units(records, (metric,)),
        conditions,
        agents,
        draw,
        xlabel="queries",
        ylabel=label,
        title=title if title is not None else f"{label} by query",
        caption=f"band: {words}.",
    )
    return save(fig, path, also)


def plot_cost_curves(
    records: Sequence[Mapping],
    path,
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    max_cost: int = COST_AUC_MAX,
    title: str | None = None,
    band: str = "std",
    also: Sequence[str] = (),
) -> Path:
    """One subplot per condition: distance as a step function of cumulative cost at c = 0..max_cost,
    the mean over (task, run) with a band, per agent."""
    max_cost = check_max_cost(max_cost)
    grid = np.arange(max_cost + 1)
    words = _check_band(band)[2]

    def draw(ax, unit_map, cond, agent):
        mean, spread = _band_of(cost_steps(unit_map, max_cost, describe(cond, agent)), band)
        draw_band(ax, grid, mean, spread, agent, step=True)

    fig = _panels(
        units(records, ("cumulative_cost", "distance")),
        conditions,
        agents,
        draw,
        xlabel="cumulative cost",
        ylabel=metric_label("distance"),
        xlim=(0, max(max_cost, 1)),
        title=title if title is not None else "distance to w* by cumulative cost",
        caption=f"band: {words}.",
    )
    return save(fig, path, also)


def plot_estimate_curves(
    records: Sequence[Mapping],
    path,
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    title: str | None = None,
    also: Sequence[str] = (),
) -> Path:
    """One subplot per condition: the mean distance to w* of the two estimates every record
    carries, the paper's mean of the belief samples (solid) and the converged maximum-likelihood
    fit (dashed), by query index, per agent."""

    def draw(ax, unit_map, cond, agent):
        for key, style in (("distance_mean", "-"), ("distance_fit", "--")):
            mean, _, _ = mean_std(query_matrix(unit_map, key))
            ax.plot(
                np.arange(mean.size),
                mean,
                style,
                color=agent_color(agent),
                lw=1.4,
                label=agent if style == "-" else None,
            )

    fig = _panels(
        units(records, ("distance_mean", "distance_fit")),
        conditions,
        agents,
        draw,
        xlabel="queries",
        ylabel=metric_label("distance"),
        title=title if title is not None else "distance to w* of the two estimates",
        caption="solid: the mean of the belief samples (the paper's estimate); dashed: the converged "
        "maximum-likelihood fit; no band.",
    )
    return save(fig, path, also)


def check_figure_options(
    records: Sequence[Mapping],
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    formats: Sequence[str] = FORMATS,
    band: str = "std",
    heatmap_agents: Sequence[str] = HEATMAP_AGENTS,
) -> None:
    """Raise what :func:`write_figures` would raise for these options, before anything is drawn
    (an unknown format, band, condition or agent)."""
    check_formats(formats)
    _check_band(band)
    select(units(records, ("distance",)), conditions, agents)


def write_figures(
    records: Sequence[Mapping],
    folder,
    *,
    conditions: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    formats: Sequence[str] = FORMATS,
    band: str = "std",
    heatmap_agents: Sequence[str] = HEATMAP_AGENTS,
) -> list[Path]:
    """Write distance, performance, cost, one interaction-type heatmap per agent of
    ``heatmap_agents`` in the records (``interaction_types_AGENT``), and estimates when the
    records carry both estimates' distances, into ``folder``, each in every format of
    ``formats`` (PNG, PDF and SVG by default).  ``conditions`` and ``agents`` choose the
    panels and curves and their order (default: all, in the paper's order); ``band`` is
    ``"std"`` or ``"sem"``.  Returns every path written, figure by figure, in ``formats``' order."""
    records = check_records(records, ("interaction", "cost", "cumulative_cost", "distance", "performance"))
    formats = check_formats(formats)
    _check_band(band)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    first, also = formats[0], formats[1:]

    def name(stem: str) -> Path:
        return folder / f"{stem}.{first}"

    drawn = [
        plot_metric_curves(
            records, "distance", name("distance"), band=band, also=also, conditions=conditions, agents=agents
        ),
        plot_metric_curves(
            records, "performance", name("performance"), band=band, also=also, conditions=conditions, agents=agents
        ),
        plot_cost_curves(records, name("cost"), band=band, also=also, conditions=conditions, agents=agents),
    ]
    present = {str(r["agent"]) for r in records}
    for agent in heatmap_agents:
        if agent in present and (agents is None or agent in agents):
            drawn.append(
                plot_interaction_heatmaps(
                    records, name(f"interaction_types_{agent}"), agents=(agent,), conditions=conditions, also=also
                )
            )
    if all(str(records[0].get(k, "")) != "" for k in ("distance_mean", "distance_fit")):
        drawn.append(plot_estimate_curves(records, name("estimates"), also=also, conditions=conditions, agents=agents))
    return [p.with_suffix("." + fmt) for p in drawn for fmt in formats]
