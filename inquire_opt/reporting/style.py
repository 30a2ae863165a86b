"""The look of every figure: agent colours, readable names, panel grid, shared legend, bands,
captions, saving.

:data:`CONDITION_LABELS` and :data:`AGENT_LABELS` are the one place where a figure's
names come from (:func:`condition_label`, :func:`agent_label`; a name they lack is shown
as it is, underscores as spaces).

Figures are drawn on :class:`matplotlib.figure.Figure` with the Agg canvas and
never touch pyplot, so they leave the user's backend and global state alone.
"""

from __future__ import annotations

import math
import textwrap
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, cast

from inquire_opt._io import atomic_write
from inquire_opt.errors import ConfigurationError

if TYPE_CHECKING:  # matplotlib is imported by the first figure, not by ``import inquire_opt``
    from matplotlib.artist import Artist
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

__all__ = [
    "DPI",
    "MAX_COLS",
    "FORMATS",
    "CONDITION_LABELS",
    "AGENT_LABELS",
    "BANDS",
    "agent_color",
    "agent_label",
    "condition_label",
    "metric_label",
    "grid_shape",
    "new_figure",
    "curve_figure",
    "shared_legend",
    "band",
    "n_text",
    "titled",
    "check_formats",
    "save",
]

DPI = 120
_PANEL_W, _PANEL_H = 4.0, 3.0  # inches per curve subplot
MAX_COLS = 4  # panels (conditions) per row before wrapping

# tab10, fixed per agent so every figure agrees.
_PALETTE = {
    "inquire": "#1f77b4",
    "inquire-weighted": "#17becf",
    "inquire-betas": "#e377c2",
    "inquire-s4": "#6baed6",
    "inquire-s16": "#08306b",
    "inquire-weighted-s4": "#7fcdbb",
    "inquire-weighted-s16": "#00441b",
    "dempref": "#ff7f0e",
    "demo-only": "#2ca02c",
    "preferences-only": "#d62728",
    "corrections-only": "#9467bd",
    "binary-only": "#8c564b",
}
_FALLBACK = ("#e377c2", "#7f7f7f", "#bcbd22", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173")

_METRIC_LABELS = {"distance": "distance to w*", "performance": "performance"}

#: figure formats written beside each other by default
FORMATS = ("png", "pdf", "svg")

#: condition name -> the name a figure shows
CONDITION_LABELS = {
    "parameter_estimation": "Parameter estimation",
    "lds_static": "Linear system, static state",
    "lds_changing": "Linear system, changing state",
    "lander_static": "Lunar Lander, static state",
    "lander_changing": "Lunar Lander, changing state",
    "pizza_static": "Pizza arrangement, static state",
    "pizza_changing": "Pizza arrangement, changing state",
}

#: agent name -> the name a legend shows
AGENT_LABELS = {
    "inquire": "INQUIRE",
    "inquire-weighted": "INQUIRE, cost-weighted",
    "inquire-betas": "INQUIRE, per-type betas",
    "inquire-s4": "INQUIRE, chooses among 4 states",
    "inquire-s16": "INQUIRE, chooses among 16 states",
    "inquire-weighted-s4": "INQUIRE, cost-weighted, 4 states",
    "inquire-weighted-s16": "INQUIRE, cost-weighted, 16 states",
    "dempref": "DemPref",
    "demo-only": "demonstrations only",
    "preferences-only": "preferences only",
    "corrections-only": "corrections only",
    "binary-only": "binary feedback only",
}

#: band -> (ddof of the standard deviation, divide by sqrt(n), caption words)
BANDS = {"std": (1, False, "\u00b11 sample standard deviation"), "sem": (1, True, "\u00b11 standard error of the mean")}


def condition_label(condition: str) -> str:
    """The readable name of a condition (:data:`CONDITION_LABELS`)."""
    return CONDITION_LABELS.get(condition, condition.replace("_", " "))


def agent_label(agent: str) -> str:
    """The readable name of an agent (:data:`AGENT_LABELS`)."""
    return AGENT_LABELS.get(agent, agent)


def agent_color(agent: str) -> str:
    """The agent's fixed colour; unknown names get a stable (crc32-keyed) fallback."""
    if agent in _PALETTE:
        return _PALETTE[agent]
    return _FALLBACK[zlib.crc32(agent.encode("utf-8")) % len(_FALLBACK)]


def metric_label(metric: str) -> str:
    """Axis label of a record column."""
    return _METRIC_LABELS.get(metric, metric)


def grid_shape(n: int) -> tuple[int, int]:
    """(rows, columns) of ``n`` panels, wrapping after :data:`MAX_COLS` columns."""
    ncols = min(n, MAX_COLS)
    return math.ceil(n / ncols), ncols


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A constrained-layout figure on its own Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def curve_figure(n_panels: int) -> tuple[Figure, list]:
    """A figure of ``n_panels`` curve subplots (unused grid cells hidden) and those axes."""
    nrows, ncols = grid_shape(n_panels)
    fig = new_figure((_PANEL_W * ncols, _PANEL_H * nrows + 0.9))
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel().tolist()
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig, axes[:n_panels]


def shared_legend(fig: Figure, axes: Sequence, agents: Sequence[str]) -> None:
    """One legend below the panels, agents in the given order."""
    handles: dict[str, Artist] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    labels = [a for a in agents if a in handles]
    if not labels:
        return
    renderer = cast("FigureCanvasAgg", fig.canvas).get_renderer()  # new_figure's canvas
    for ncols in range(min(len(labels), 7), 0, -1):  # as many columns as fit the figure's width
        legend = fig.legend(
            [handles[a] for a in labels],
            [agent_label(a) for a in labels],
            loc="outside lower center",
            ncols=ncols,
            frameon=False,
        )
        if ncols == 1 or legend.get_window_extent(renderer).width <= 0.98 * fig.bbox.width:
            break
        legend.remove()
    rows = math.ceil(len(labels) / ncols)
    if rows > 1:  # the legend takes its own room, not the panels'
        fig.set_figheight(fig.get_figheight() + 0.22 * (rows - 1))


def band(ax, x, mean, std, agent: str, step: bool = False) -> None:
    """The agent's mean curve (a step function with ``step``) and its band ``mean +- std``."""
    color = agent_color(agent)
    kw = {"where": "post"} if step else {}
    if step:
        ax.step(x, mean, color=color, label=agent, linewidth=1.6, **kw)
    else:
        ax.plot(x, mean, color=color, label=agent, linewidth=1.6, marker="o", markersize=2.5)
    ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.18, linewidth=0, step="post" if step else None)


def n_text(counts: Sequence[int]) -> str:
    """ "n = 10 learning runs" (or "n = 2-10 learning runs" when the curves average different
    numbers of (task, run) units)."""
    lo, hi = min(counts), max(counts)
    return f"n = {lo} learning run{'s' if hi != 1 else ''}" if lo == hi else f"n = {lo}-{hi} learning runs"


def titled(fig: Figure, title: str, caption: str = "") -> None:
    """The figure's title and, below it, its caption (what n and the band are), each wrapped to
    the figure's width so that neither is cut off."""
    chars = max(20, int(fig.get_figwidth() * 72 / 7.5))  # about 7.5 points per character at 11 pt
    text = textwrap.fill(title, chars)
    if caption:
        text += "\n" + textwrap.fill(caption, int(chars * 1.2))
    fig.suptitle(text, fontsize=11 if not caption else 10)


def check_formats(formats) -> tuple[str, ...]:
    """``formats`` as a tuple of figure formats (png, pdf, svg); anything else raises."""
    formats = tuple(dict.fromkeys(formats))
    unknown = [f for f in formats if f not in FORMATS]
    if unknown or not formats:
        raise ConfigurationError(f"figure formats are {', '.join(FORMATS)}, got {list(formats)}")
    return formats


def save(fig: Figure, path, also: Sequence[str] = ()) -> Path:
    """Write ``fig`` to ``path`` (its format named by its suffix, PNG when it has none) and, beside
    it, in each format of ``also`` (the suffix replaced), each atomically (temp file in the same
    folder, then os.replace); returns ``path``."""
    path = Path(path)
    own = path.suffix.lstrip(".").lower() or "png"
    for i, fmt in enumerate(check_formats((own, *also))):
        target = path if fmt == own else path.with_suffix("." + fmt)
        atomic_write(target, lambda fh, fmt=fmt: fig.savefig(fh, format=fmt, dpi=DPI))
        if i == 0:  # the layout is done: the other formats draw the same positions without redoing it
            fig.set_layout_engine("none")
    return path
