"""Metrics of Algorithm 3 and the AUC tables (Fig. 4).

- distance: ``arccos(w_hat . w*) / pi`` in [0, 1];
- performance: mean over test states of
  ``(phi(t).w* - phi(t_min).w*) / (phi(t_max).w* - phi(t_min).w*)`` with t the
  optimal trajectory under ``w_hat``; values above 1 mean the optimiser found
  a better trajectory under ``w_hat`` than under ``w*`` (a local optimum) and
  are kept, and counted, not clipped;
- AUC (as in the reference implementation): the sum over query indices
  0..K of the mean curve over tasks and runs (K + 1 points, index 0 is the
  estimate before any query);
- cost AUC: distance as a step function of cumulative cost, summed at the
  integer costs 0..200 (the value at cost c is the distance after the last
  query whose cumulative cost is <= c), averaged over tasks and runs.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Iterable, Mapping, Sequence

import numpy as np

__all__ = ["auc_table", "cost_auc", "COST_AUC_MAX"]

COST_AUC_MAX = 200


def _curves(records: Iterable[Mapping], key: str) -> dict[str, np.ndarray]:
    """agent -> (units, K + 1) array of ``key`` by query index."""
    by_unit: dict[str, dict[tuple, dict[int, float]]] = defaultdict(lambda: defaultdict(dict))
    for r in records:
        by_unit[r["agent"]][(r["task"], r["run"])][int(r["query"])] = float(r[key])
    out = {}
    for agent, units in by_unit.items():
        k = max(max(q) for q in units.values())
        out[agent] = np.array([[u.get(i, np.nan) for i in range(k + 1)] for u in units.values()])
    return out


def cost_auc(records: Sequence[Mapping], max_cost: int = COST_AUC_MAX) -> dict[str, float]:
    """Per agent: sum over c = 0..max_cost of the mean distance at cumulative cost c."""
    dist = _curves(records, "distance")
    cost = _curves(records, "cumulative_cost")
    grid = np.arange(max_cost + 1)
    out = {}
    for agent in dist:
        d, c = dist[agent], cost[agent]
        steps = np.empty((d.shape[0], grid.size))
        for u in range(d.shape[0]):
            idx = np.searchsorted(c[u], grid, side="right") - 1  # last query with cost <= c
            steps[u] = d[u, idx]
        out[agent] = float(steps.mean(axis=0).sum())
    return out


def auc_table(records: Sequence[Mapping], max_cost: int = COST_AUC_MAX) -> dict[str, dict[str, float]]:
    """agent -> {"distance", "performance", "cost"} AUC values."""
    table: dict[str, dict[str, float]] = {}
    costs = cost_auc(records, max_cost)
    for metric in ("distance", "performance"):
        for agent, curves in _curves(records, metric).items():
            table.setdefault(agent, {})[metric] = float(np.nanmean(curves, axis=0).sum())
    for agent, value in costs.items():
        table[agent]["cost"] = value
    return table
