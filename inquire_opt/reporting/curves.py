"""Records -> curves and their areas: the metrics of Algorithm 3 and the AUCs of Fig. 4.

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

Runs of different lengths (a stopping rule ended some early): a run's last value is
carried forward over the queries it did not ask (the query curves and AUCs) and, as
before, over the cost it did not spend (the cost curve and AUC): a run that stopped is
judged by the estimate it stopped with, over the whole budget, never by the mean of the
runs that went on.

Records are dicts, one per (condition, agent, task, run, query), as written by a
run or a campaign and possibly read back from CSV (so every value may be a
string).  A *unit* is one (task, run) of one agent in one condition; records
without a ``condition`` (those of ``inquire-opt run``) are one condition, "".
Means and standard deviations are over units, ignoring missing (NaN) values;
standard deviations are population ones (ddof=0) unless asked otherwise (the figures'
bands use the sample standard deviation, ddof=1).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from inquire_opt.errors import ConfigurationError

__all__ = [
    "COST_AUC_MAX",
    "UNIT_KEYS",
    "UnitMap",
    "check_records",
    "check_max_cost",
    "describe",
    "units",
    "query_matrix",
    "cost_steps",
    "mean_std",
    "metric_curves",
    "cost_curve",
    "unit_auc",
    "cost_auc",
    "auc_table",
]

COST_AUC_MAX = 200

#: the keys that name a record's unit and query index
UNIT_KEYS = ("condition", "agent", "task", "run", "query")
_TEXT_KEYS = ("interaction",)

#: (task, run) -> query index -> {key: parsed value}
UnitMap = Mapping[tuple[str, str], Mapping[int, Mapping]]


# ----------------------------------------------------------------- record parsing


def _float(value, key: str, index: int) -> float:
    if value is None or (isinstance(value, str) and value.strip() == ""):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"record {index}: {key}={value!r} is not a number") from None


#: the interval a recorded value lies in (a value outside it, or a NaN or infinity written as
#: such, is impossible: the records were damaged); an empty cell stays a missing value
_BOUNDS = {
    "distance": (0.0, 1.0),
    "distance_mean": (0.0, 1.0),
    "distance_fit": (0.0, 1.0),
    "cost": (0.0, math.inf),
    "cumulative_cost": (0.0, math.inf),
    "performance": (-math.inf, math.inf),
    "performance_mean": (-math.inf, math.inf),
    "performance_fit": (-math.inf, math.inf),
}


def _checked(x: float, raw, key: str, index: int, record: Mapping) -> float:
    bounds = _BOUNDS.get(key)
    if bounds is None or (isinstance(raw, str) and raw.strip() == "") or raw is None:
        return x
    low, high = bounds
    if not math.isfinite(x) or not low <= x <= high:
        where = ", ".join(f"{k}={record.get(k)}" for k in ("condition", "agent", "task", "run", "query") if k in record)
        limits = (
            f"a {key} lies in [{low:g}, {high:g}]"
            if math.isfinite(high) or math.isfinite(low)
            else f"a {key} is a finite number"
        )
        raise ConfigurationError(
            f"record {index} ({where}): {key}={raw!r} is impossible ({limits}): the records are damaged"
        )
    return x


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


def check_records(records, keys: Sequence[str], *, condition: bool = True, purpose: str = "figures") -> list[Mapping]:
    """``records`` as a list; raises unless it is a non-empty list of mappings, each with the
    unit keys (``condition`` only if ``condition``) and ``keys``."""
    if records is None:
        raise ConfigurationError("no records to plot (got None)")
    records = list(records)
    if not records:
        raise ConfigurationError("no records to plot: the record list is empty")
    base = UNIT_KEYS if condition else UNIT_KEYS[1:]
    need = tuple(dict.fromkeys((*base, *keys)))
    for i, r in enumerate(records):
        if not isinstance(r, Mapping):
            raise ConfigurationError(f"record {i} is a {type(r).__name__}, not a mapping")
        missing = [k for k in need if k not in r]
        if missing:
            raise ConfigurationError(
                f"record {i} lacks key(s) {missing}; {purpose} need {list(need)} (have {sorted(map(str, r))})"
            )
    return records


def units(
    records: Iterable[Mapping], keys: Sequence[str], *, condition: bool = True, purpose: str = "figures"
) -> dict[tuple[str, str], dict[tuple[str, str], dict[int, dict]]]:
    """(condition, agent) -> (task, run) -> query -> {key: parsed value}, in the records' order.

    Numbers are parsed to float (NaN where empty), ``interaction`` to a stripped string.
    Without ``condition`` the records need no ``condition`` key (its absence is condition "").
    Two records of one (condition, agent, task, run, query) raise."""
    records = check_records(records, keys, condition=condition, purpose=purpose)
    out: dict = defaultdict(lambda: defaultdict(dict))
    for i, r in enumerate(records):
        q = _query(r["query"], i)
        unit = out[(str(r.get("condition", "")), str(r["agent"]))][(_ident(r["task"]), _ident(r["run"]))]
        if q in unit:
            raise ConfigurationError(
                f"record {i}: duplicate record for condition={r.get('condition', '')!r} agent={r['agent']!r} "
                f"task={r['task']!r} run={r['run']!r} query={q} (records from two campaigns mixed?)"
            )
        row: dict[str, float | str] = {}
        for k in keys:
            if k in _TEXT_KEYS:
                v = r[k]
                row[k] = "" if v is None else str(v).strip()
            else:
                row[k] = _checked(_float(r[k], k, i), r[k], k, i, r)
        unit[q] = row
    return out


# ----------------------------------------------------------------- unit x query matrices


def query_matrix(unit_map: UnitMap, key: str, k: int | None = None) -> np.ndarray:
    """(units, K + 1) array of ``key`` by query index 0..K (K defaults to the largest query index
    of any unit).  A unit that ends before K (a run a stopping rule ended) keeps its last value
    over the queries it did not ask (carried forward); NaN where a unit lacks a query before its last."""
    if k is None:
        k = max(max(u) for u in unit_map.values())
    return np.array(
        [
            [u[i][key] if i in u else (u[max(u)][key] if i > max(u) else math.nan) for i in range(k + 1)]
            for u in unit_map.values()
        ]
    )


def check_max_cost(max_cost) -> int:
    """``max_cost`` as an int; raises unless it is an integer >= 0."""
    if isinstance(max_cost, bool) or not isinstance(max_cost, (int, np.integer)) or max_cost < 0:
        raise ConfigurationError(f"max_cost must be an integer >= 0, got {max_cost!r}")
    return int(max_cost)


def cost_steps(unit_map: UnitMap, max_cost: int = COST_AUC_MAX, where: str = "") -> np.ndarray:
    """(units, max_cost + 1): each unit's distance after its last query with cumulative cost <= c,
    at the integer costs c = 0..max_cost (the query-0 distance before its first cost).
    ``where`` names the (condition, agent) in errors."""
    grid = np.arange(check_max_cost(max_cost) + 1)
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


def mean_std(x: np.ndarray, ddof: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Column mean, standard deviation (population with ``ddof=0``, sample with ``ddof=1``) and
    count of the finite values of ``x`` (units, points); NaN where a column has too few values,
    without empty-slice warnings."""
    valid = np.isfinite(x)
    n = valid.sum(axis=0)
    filled = np.where(valid, x, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, filled.sum(axis=0) / np.maximum(n, 1), math.nan)
        dev = np.where(valid, x - mean, 0.0)
        std = np.where(n > ddof, np.sqrt((dev**2).sum(axis=0) / np.maximum(n - ddof, 1)), math.nan)
    return mean, std, n


# ----------------------------------------------------------------- curves


def describe(condition: str, agent: str) -> str:
    """How errors name a (condition, agent)."""
    return f"condition={condition!r} agent={agent!r}"


def metric_curves(records: Sequence[Mapping], metric: str) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """(condition, agent) -> (mean, std) over (task, run) units of ``metric`` at queries 0..K."""
    out = {}
    for key, unit_map in units(records, (metric,)).items():
        mean, std, _ = mean_std(query_matrix(unit_map, metric))
        out[key] = (mean, std)
    return out


def cost_curve(records: Sequence[Mapping], max_cost: int = COST_AUC_MAX) -> np.ndarray:
    """Mean over (task, run) of distance as a step function of cumulative cost, at c = 0..max_cost.

    ``records`` must hold one agent in one condition. The value at cost c is the
    distance after the last query whose cumulative cost is <= c (as in
    :func:`cost_auc`, whose value is this curve's sum)."""
    max_cost = check_max_cost(max_cost)
    by_key = units(records, ("cumulative_cost", "distance"))
    if len(by_key) != 1:
        raise ConfigurationError(
            f"cost_curve needs the records of one (condition, agent); got {sorted(by_key)}: filter them first"
        )
    (((cond, agent), unit_map),) = by_key.items()
    mean, _, _ = mean_std(cost_steps(unit_map, max_cost, describe(cond, agent)))
    return mean


# ----------------------------------------------------------------- areas under the curves


def unit_auc(
    unit_map: UnitMap, max_cost: int = COST_AUC_MAX, where: str = "", k: int | None = None
) -> dict[str, float]:
    """{"distance", "performance", "cost"} AUC of one (condition, agent)'s units: the sums of the
    mean distance and performance curves over queries 0..K (``k``; default the units' largest
    query index) and of the mean cost step curve."""
    out = {m: float(mean_std(query_matrix(unit_map, m, k))[0].sum()) for m in ("distance", "performance")}
    out["cost"] = float(mean_std(cost_steps(unit_map, max_cost, where))[0].sum())
    return out


def _agent_units(records: Sequence[Mapping], keys: Sequence[str]) -> dict[str, UnitMap]:
    """agent -> its units, for the records of one condition."""
    by_key = units(records, keys, condition=False, purpose="AUC tables")
    conditions = list(dict.fromkeys(c for c, _ in by_key))
    if len(conditions) > 1:
        raise ConfigurationError(
            f"an AUC table needs the records of one condition; got {conditions} (tables.auc_by_condition takes several)"
        )
    return {agent: unit_map for (_, agent), unit_map in by_key.items()}


def cost_auc(records: Sequence[Mapping], max_cost: int = COST_AUC_MAX) -> dict[str, float]:
    """Per agent (records of one condition): sum over c = 0..max_cost of the mean distance at cumulative cost c."""
    records = list(records)
    if not records:
        return {}
    return {
        agent: float(mean_std(cost_steps(unit_map, max_cost, f"agent={agent!r}"))[0].sum())
        for agent, unit_map in _agent_units(records, ("cumulative_cost", "distance")).items()
    }


def auc_table(records: Sequence[Mapping], max_cost: int = COST_AUC_MAX) -> dict[str, dict[str, float]]:
    """agent -> {"distance", "performance", "cost"} AUC values, for the records of one condition
    (agents in the order they first occur); every agent's curves run to the largest query index
    of the condition's records, so an agent whose runs stopped early is summed over as many points."""
    records = list(records)
    if not records:
        return {}
    by_agent = _agent_units(records, ("distance", "performance", "cumulative_cost"))
    k = max(max(u) for unit_map in by_agent.values() for u in unit_map.values())
    return {agent: unit_auc(unit_map, max_cost, f"agent={agent!r}", k) for agent, unit_map in by_agent.items()}
