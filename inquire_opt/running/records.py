"""What a learning run records: one row per query, and the per-query clock.

A record (one dict per agent, task, run and query index 0..K) holds

- the base columns :data:`RECORD_FIELDS` (what was asked, its cost, the distance and
  performance of both estimates, the belief's spread, the fit's status), which every
  saved unit carries, old ones too;
- the query columns :data:`QUERY_FIELDS`: which trajectories were shown
  (``shown``: indices into the query's sample set T_k, which
  :func:`inquire_opt.running.experiment.prepare_run` recomputes from the seed, and
  ``shown_phi``: their features), the answer (``answer``, ``answer_phi``: the type's
  :meth:`~inquire_opt.core.interactions.InteractionType.answer_columns`, which may add
  columns of its own; ``skipped`` = 1 in the record of a declined question), the
  estimates ``w_hat`` (the fit) and ``w_mean`` (the belief's mean), and ``w_star``;
  vectors are lists of floats (JSON in a unit file, the same text in a CSV cell);
- ``value_TYPE``: the best acquisition value each considered interaction type offered
  at that query (:attr:`Selection.values`; empty for a type not considered);
- with asking options (:mod:`inquire_opt.learning.asking`) only: ``stop``, in a run's last
  record, why it ended (``value``, ``kl``, ``spread``, ``budget``, or ``queries`` after all K);
  with batches (B > 1) ``batch`` (1, 2, ...) and ``batch_set`` (the query index whose sample
  set T the question came from: a batch pools its B query states' sets).  Within a batch the
  belief changes once, so the records before a batch's last show the belief before it; a
  batch's ``gain`` by the conditional method is the gain under the fantasised answers to the
  questions chosen before it (:mod:`inquire_opt.learning.batch`).

Records depend on the seed alone, so the clock is kept apart: the time of each
query's selection and update goes into the unit's timing (``query_select_seconds``,
``query_update_seconds``) and from there into ``times.csv`` (:func:`time_rows`).

:class:`QueryRecord` is what ``on_query`` receives after every query.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from inquire_opt.core.types import SKIP, Belief, Query
from inquire_opt.learning.agents import Selection

__all__ = [
    "RECORD_FIELDS",
    "QUERY_FIELDS",
    "TIME_FIELDS",
    "QueryRecord",
    "OnQuery",
    "query_columns",
    "record_fields",
    "time_rows",
    "unit_rows",
]

#: the base columns, in every saved record (a unit file lacking one is damaged)
RECORD_FIELDS = (
    "agent",
    "task",
    "run",
    "query",
    "interaction",
    "gain",
    "cost",
    "cumulative_cost",
    "distance",
    "performance",
    "above_optimum",
    "spread",
    "estimate_status",
    "distance_mean",
    "distance_fit",
    "performance_mean",
    "performance_fit",
    "estimate_iterations",
)

#: what was asked and learned (records of earlier versions lack them)
QUERY_FIELDS = ("n_shown", "shown", "answer", "shown_phi", "answer_phi", "w_hat", "w_mean", "w_star")

#: the columns of ``times.csv`` after the unit's keys
TIME_FIELDS = ("query", "select_seconds", "update_seconds")

#: prefix of the best-value-per-type columns
VALUE_PREFIX = "value_"


@dataclass(frozen=True, eq=False)
class QueryRecord:
    """One finished query, as handed to ``on_query``: the unit (``agent``, ``task``, ``run``),
    the query index ``query`` (1..K), the agent's :class:`Selection` (the query, its value and
    every type's best value), the teacher's ``answer``, the updated :class:`Belief`, the
    record ``row`` as saved, and the seconds spent selecting and updating."""

    agent: str
    task: int
    run: int
    query: int
    selection: Selection
    answer: Any
    belief: Belief
    row: Mapping[str, Any]
    select_seconds: float
    update_seconds: float


#: the type of the ``on_query`` callback of :func:`run_unit` and :func:`run_experiment`
OnQuery = Callable[[QueryRecord], None]


def _vector(x: Any) -> list[float]:
    return np.asarray(x, dtype=float).ravel().tolist()


def _shown(query: Query) -> tuple[list[int] | None, list[list[float]] | None]:
    """Indices into T and features of the shown trajectories; ``(None, None)`` when the
    query shows its whole sample set (a demonstration) or names no indices."""
    if query.samples is not None and query.trajectories is query.samples:
        return None, None
    phi = np.asarray(query.trajectories.phi, dtype=float).tolist()
    if query.index is None:
        return None, phi
    index = query.index if isinstance(query.index, tuple) else (query.index,)
    return [int(i) for i in index], phi


def query_columns(selection: Selection | None, answer: Any, belief: Belief, w_star: np.ndarray) -> dict:
    """The :data:`QUERY_FIELDS` and ``value_TYPE`` columns of one record (``selection`` None:
    the record before any query)."""
    shown, shown_phi, n_shown, values = None, None, 0, {}
    answer_cols: dict = {"answer": None, "answer_phi": None}
    if selection is not None:
        shown, shown_phi = _shown(selection.query)
        n_shown = len(selection.query.trajectories)
        if answer is SKIP:
            answer_cols["skipped"] = 1
        else:  # the type's own columns (the paper's four: an index or bool as an int, a trajectory's features)
            answer_cols = dict(selection.query.kind.answer_columns(selection.query, answer))
        values = {VALUE_PREFIX + t: float(v) for t, v in selection.values.items()}
    extra = {k: v for k, v in answer_cols.items() if k not in ("answer", "answer_phi")}
    return {
        "n_shown": n_shown,
        "shown": shown,
        "answer": answer_cols.get("answer"),
        "shown_phi": shown_phi,
        "answer_phi": answer_cols.get("answer_phi"),
        "w_hat": _vector(belief.w_hat),
        "w_mean": _vector(belief.mean),
        "w_star": _vector(w_star),
        **values,
        **extra,
    }


def record_fields(records: Iterable[Mapping], *, condition: bool = True) -> list[str]:
    """The columns to write for ``records``: ``condition`` (with ``condition``), the base
    columns, the query columns, the ``value_TYPE`` columns in the order the types first
    appear, then any other key the records hold."""
    records = list(records)
    keys = list(dict.fromkeys(k for r in records for k in r))
    base = (["condition"] if condition else []) + list(RECORD_FIELDS)
    query = [f for f in QUERY_FIELDS if f in keys]
    values = [k for k in keys if k.startswith(VALUE_PREFIX)]
    return list(dict.fromkeys([*base, *query, *values, *keys]))


def unit_rows(timings: Sequence[Mapping]) -> list[dict]:
    """The timings without their per-query lists: the rows of ``units.csv``."""
    return [{k: v for k, v in t.items() if not isinstance(v, (list, tuple))} for t in timings]


def time_rows(timings: Sequence[Mapping]) -> list[dict]:
    """One row per query of every timing that carries the per-query clock: the unit's keys
    (``condition`` when present, ``agent``, ``task``, ``run``) and :data:`TIME_FIELDS`."""
    rows = []
    for t in timings:
        select, update = t.get("query_select_seconds"), t.get("query_update_seconds")
        if not isinstance(select, (list, tuple)) or not isinstance(update, (list, tuple)):
            continue
        keys = {k: t[k] for k in ("condition", "agent", "task", "run") if k in t}
        rows += [
            {**keys, "query": q, "select_seconds": s, "update_seconds": u}
            for q, (s, u) in enumerate(zip(select, update), start=1)
        ]
    return rows
