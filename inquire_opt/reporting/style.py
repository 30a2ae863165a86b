"""The look of every figure: agent colours, labels, panel grid, shared legend, bands, saving.

Figures are drawn on :class:`matplotlib.figure.Figure` with the Agg canvas and
never touch pyplot, so they leave the user's backend and global state alone.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path
from typing import Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from inquire_opt._io import atomic_write

__all__ = ["DPI", "MAX_COLS", "agent_color", "metric_label", "grid_shape", "new_figure", "curve_figure",
           "shared_legend", "band", "save"]

DPI = 120
_PANEL_W, _PANEL_H = 4.0, 3.0  # inches per curve subplot
MAX_COLS = 4  # panels (conditions) per row before wrapping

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

_METRIC_LABELS = {"distance": "distance to w*", "performance": "performance"}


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
    handles = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    labels = [a for a in agents if a in handles]
    if labels:
        fig.legend(
            [handles[a] for a in labels], labels, loc="outside lower center", ncols=min(len(labels), 7), frameon=False
        )


def band(ax, x, mean, std, agent: str, step: bool = False) -> None:
    """The agent's mean curve (a step function with ``step``) and its +-1 std band."""
    color = agent_color(agent)
    kw = {"where": "post"} if step else {}
    if step:
        ax.step(x, mean, color=color, label=agent, linewidth=1.6, **kw)
    else:
        ax.plot(x, mean, color=color, label=agent, linewidth=1.6, marker="o", markersize=2.5)
    ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.18, linewidth=0, step="post" if step else None)


def save(fig: Figure, path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temp file in the same folder, then os.replace)."""
    path = Path(path)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=DPI))
    return path
