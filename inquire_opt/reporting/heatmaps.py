"""Fig. 1: which interaction type an agent asks at each query.

- :func:`interaction_fractions`: per (condition, agent), the fraction of (task,
  run) units that asked each type at each query 1..K;
- :func:`plot_interaction_heatmaps`: those fractions as heatmaps, a block of panels per
  agent (one agent per figure in :func:`figures.write_figures`), every panel with the
  same rows: the types asked in any drawn condition, grey where no agent asked a type in
  that condition.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import colormaps
from matplotlib.ticker import MaxNLocator

from inquire_opt.core.interactions import PAPER_INTERACTIONS
from inquire_opt.errors import ConfigurationError
from inquire_opt.reporting.curves import UnitMap, units
from inquire_opt.reporting.ordering import select
from inquire_opt.reporting.style import agent_label, condition_label, grid_shape, n_text, new_figure, save, titled

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.image import AxesImage

__all__ = ["INTERACTION_TYPES", "HEATMAP_AGENTS", "interaction_fractions", "plot_interaction_heatmaps"]

#: the paper's four types, in the order of its tables; any other type follows, by name
INTERACTION_TYPES = tuple(t.name for t in PAPER_INTERACTIONS)

#: the agents whose heatmaps the report draws: INQUIRE unweighted and cost-weighted (Fig. 1)
HEATMAP_AGENTS = ("inquire", "inquire-weighted")


def _type_order(types: Iterable[str]) -> tuple[str, ...]:
    types = set(types) - {""}
    known = [t for t in INTERACTION_TYPES if t in types]
    return tuple(known + sorted(types - set(known)))


def _fractions(unit_map: UnitMap, types: Sequence[str]) -> np.ndarray:
    """(len(types), K): ``[j, q - 1]`` the fraction of the units reaching query q that asked ``types[j]``."""
    k = max(max(u) for u in unit_map.values())
    out = np.full((len(types), k), math.nan)
    for q in range(1, k + 1):
        asked = [u[q]["interaction"] for u in unit_map.values() if q in u]
        if asked:
            for j, t in enumerate(types):
                out[j, q - 1] = sum(a == t for a in asked) / len(asked)
    return out


def _condition_types(by_key: Mapping[tuple[str, str], UnitMap], condition: str) -> tuple[str, ...]:
    return _type_order(
        row["interaction"]
        for (c, _), unit_map in by_key.items()
        if c == condition
        for unit in unit_map.values()
        for q, row in unit.items()
        if q > 0
    )


def interaction_fractions(
    records: Sequence[Mapping], agent: str, condition: str, types: Sequence[str] | None = None
) -> tuple[tuple[str, ...], np.ndarray]:
    """Fraction of (task, run) units of ``agent`` in ``condition`` that asked each type at each query.

    Returns ``(types, array)`` with ``array[j, q - 1]`` for query q = 1..K; the
    denominator is the number of units that reached query q (NaN if none).
    ``types`` defaults to the interaction types that occur in ``condition`` for
    any agent in ``records``, in the order demonstration, preference,
    correction, binary (then any others by name)."""
    by_key = units(records, ("interaction",))
    if (condition, agent) not in by_key:
        have = sorted(by_key)
        raise ConfigurationError(f"no records for agent={agent!r} in condition={condition!r}; have {have}")
    if types is None:
        types = _condition_types(by_key, condition)
    types = tuple(types)
    return types, _fractions(by_key[(condition, agent)], types)


def plot_interaction_heatmaps(
    records: Sequence[Mapping],
    path: str | Path,
    *,
    agents: Sequence[str] = HEATMAP_AGENTS,
    conditions: Sequence[str] | None = None,
    title: str | None = None,
    also: Sequence[str] = (),
) -> Path:
    """Fig. 1: per agent (a block of rows; absent agents skipped) and condition (panels), the
    fraction of (task, run) units that asked each interaction type at each query 1..K.  Every
    panel has the same rows (the types asked in any drawn condition); a type no agent asked in
    a condition is grey there.  Written to ``path`` and in the formats ``also`` beside it.

    If none of ``agents`` is in the records the figure says so instead of failing,
    so that :func:`figures.write_figures` works for campaigns without INQUIRE agents."""
    by_key = units(records, ("interaction",))
    conds, ags = select(by_key, conditions, agents, require_agents=False)
    ags = [a for a in ags if any((c, a) in by_key for c in conds)]
    if not ags:
        fig = new_figure((6, 2))
        fig.text(0.5, 0.5, f"no records for agent(s) {list(agents)}\nin condition(s) {conds}", ha="center", va="center")
        return save(fig, path, also)
    asked_by_cond = {c: set(_condition_types(by_key, c)) for c in conds}
    types = _type_order(t for asked in asked_by_cond.values() for t in asked)  # the same rows in every panel
    fig, blocks = _agent_blocks(len(ags), len(conds), len(types))
    image: AxesImage | None = None
    used: list[Axes] = []
    counts: list[int] = []
    for agent, block in zip(ags, blocks):
        for ax, cond in zip(block, conds):
            used.append(ax)
            if (cond, agent) not in by_key or not types:
                _no_data(ax)
            else:
                image = _heatmap(ax, by_key[(cond, agent)], types, asked_by_cond[cond])
                counts.append(len(by_key[(cond, agent)]))
            ax.set_title(condition_label(cond) + (f"\n{agent_label(agent)}" if len(ags) > 1 else ""), fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=used, shrink=0.9).set_label("fraction of runs")
    names = " and ".join(agent_label(a) for a in ags)
    caption = (
        f"Colour: the fraction of the {n_text(counts or [0])} that asked the type at that "
        "query; grey: no agent asked that type in that condition."
    )
    titled(fig, title if title is not None else f"Interaction type {names} asks at each query", caption)
    return save(fig, path, also)


def _agent_blocks(n_agents: int, n_conditions: int, n_types: int) -> tuple[Figure, list[list[Axes]]]:
    """The figure and, per agent, the axes of its panels, one per condition: conditions wrap after
    MAX_COLS columns and each agent gets its own block of rows; the block's unused axes are hidden."""
    rows_per_agent, ncols = grid_shape(n_conditions)
    nrows = n_agents * rows_per_agent
    fig = new_figure((3.4 * ncols + 2.6, nrows * (0.42 * max(2, n_types) + 1.3) + 1.4))
    grid = fig.subplots(nrows, ncols, squeeze=False)
    blocks = []
    for i in range(n_agents):
        block = grid[i * rows_per_agent : (i + 1) * rows_per_agent].ravel()
        for ax in block[n_conditions:]:
            ax.set_visible(False)
        blocks.append(list(block[:n_conditions]))
    return fig, blocks


def _no_data(ax: Axes) -> None:
    """A panel of an agent without records in the condition."""
    ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def _heatmap(ax: Axes, unit_map: UnitMap, types: Sequence[str], asked: Collection[str]) -> AxesImage:
    """One panel: the fraction of the units asking each of ``types`` (rows) at each query 1..K
    (columns); a type not in ``asked`` (no agent asked it in the condition) is grey."""
    frac = _fractions(unit_map, types)
    frac[[t not in asked for t in types]] = math.nan
    k = frac.shape[1]
    image = ax.imshow(
        np.ma.masked_invalid(frac),
        cmap=colormaps["viridis"].with_extremes(bad="#dddddd"),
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
    return image
