"""Batch queries: B questions, of any mix of types, before the next update of the belief.

A crowd study sends several questions at once, and a belief update (the expensive part of
a query with the paper's gradient-ascent sampler) is paid once per batch instead of once
per question.  The batch is chosen from the sample sets of the batch's B query states
(one state B times in the static condition, with B different sample sets), pooled: every
query of every type the agent may ask, from every set, competes by the agent's own score
(Eq. 10: the gain, over log cost for the weighted agent, times the answer probability
for an agent with an answer model).

- ``"greedy"``: the B best-scoring distinct queries of the pool, scored once under the
  current belief (APReL's "greedy" batch, across types).  It tends to ask near-copies of
  one question: two preferences between nearly the same trajectories score alike.
- ``"conditional"``: greedy conditional gain with sampled answers.  The first query is
  the best of the pool; each further query is the best under the belief as it would be
  after the queries already in the batch were answered: ``scenarios`` times, a weight
  vector ``w_s`` is drawn from the belief's samples, an answer to every chosen query is
  drawn from the learner's own response model at ``w_s`` (the type's
  :meth:`~inquire_opt.core.interactions.InteractionType.query_log_probabilities`), the M
  samples are reweighted by the likelihood of those answers and resampled (systematic
  resampling), and the gains are computed under the resampled samples; the gains are
  averaged over the scenarios.  A query whose answer the batch already implies thus gains
  little, and the batch spreads over what is still unknown.  This is the greedy
  maximisation of the batch's joint information gain (submodular for a fixed belief:
  Krause and Guestrin's greedy mutual information), with the conditional term estimated by
  fantasised answers as batch Bayesian optimisation does (BoTorch's fantasy models);
  APReL's batch methods (greedy, medoids, boundary medoids, successive elimination, DPP)
  are its reference for preferences, where they buy diversity through the feature
  differences of the pairs instead.

  The fantasised gains are computed for a *shortlist*: the ``shortlist`` best queries (by
  the agent's score under the current belief; default :data:`SHORTLIST`) of every type and
  sample set, as APReL's batch methods first reduce the query set to the best
  ``reduced_size`` by the acquisition function.  Resampled samples are rows of the belief's
  samples, so a fantasised belief is the belief's M samples with weights ``pi`` (how often
  each was drawn, over M): the choice probabilities ``P(c | q, w_m)`` of a shortlisted
  query are computed once per batch and every scenario only reweights them,
  ``gain = sum_m pi_m sum_c P log P - sum_c Pbar log Pbar`` with ``Pbar = P pi`` (the
  information gain; ``1 - sum_c Pbar^2`` for volume removal) -- the same number as the
  kernel's gain over the resampled rows, without scoring a sample set again.  What that
  saves at the paper's size (docs/asking.rst): ``python benchmarks/bench_asking.py --time-batch``.

A batch holds no query twice; a type asked once per state (a demonstration, for an agent
asking several types) is asked once per state per batch.  With B = 1 both methods are the
agent's own :meth:`~inquire_opt.learning.agents.InquireAgent.select`, and the experiment then
calls it directly: records are the sequential agent's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from numpy.random import Generator

from inquire_opt._arrays import same_array
from inquire_opt.acquisition._blocks import xlogx
from inquire_opt.acquisition.information_gain import reward_matrix
from inquire_opt.core.interactions import InteractionType
from inquire_opt.core.interactions.correction import Correction
from inquire_opt.core.types import Query, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import InquireAgent, Selection
from inquire_opt.learning.asking import BATCH_METHODS, DEFAULT_SCENARIOS, check_batch

__all__ = [
    "BATCH_METHODS",
    "DEFAULT_SCENARIOS",
    "SHORTLIST",
    "select_batch",
    "query_log_probabilities",
    "log_probabilities_of",
    "correction_rows",
    "weighted_values",
    "fantasy_samples",
    "fantasy_indices",
    "check_batch",
    "WEIGHTED_ACQUISITIONS",
]

#: the most entries a generic dense log-probability block may hold (its columns are split to fit)
BLOCK_ENTRIES = 1 << 22
#: the queries per type and sample set whose gains the conditional batch estimates under fantasised beliefs
SHORTLIST = 100
#: the acquisitions :func:`weighted_values` computes under weighted samples (others re-score the whole pool)
WEIGHTED_ACQUISITIONS = ("information-gain", "volume-removal")


def log_probabilities_of(agent: InquireAgent, queries: Sequence[Query], omega: np.ndarray) -> np.ndarray:
    """``log P(c | query, w)`` as (L, C, M) for L queries of one type over one sample set, for
    the M rows of ``omega``, by the type at the agent's beta for it.  A type without its own
    per-query method is computed from its dense (Q, C, M) array in blocks of weight columns
    (at most :data:`BLOCK_ENTRIES` entries each; every column depends on its own weight vector
    alone), once for all L queries."""
    kind = queries[0].kind
    samples = queries[0].samples if queries[0].samples is not None else queries[0].trajectories
    r = agent.betas.rewards(kind.name, reward_matrix(samples.phi, omega, agent.beta))
    if type(kind).query_log_probabilities is not InteractionType.query_log_probabilities:
        stacked: np.ndarray = np.stack([np.asarray(kind.query_log_probabilities(q, r), dtype=float) for q in queries])
        return stacked
    rows = [kind.position(q) for q in queries]
    if isinstance(kind, Correction) and type(kind).log_probabilities is Correction.log_probabilities:
        return correction_rows(r, rows)
    n = r.shape[0]
    block = max(1, BLOCK_ENTRIES // max(1, kind.num_queries(n) * n))
    parts = [
        np.asarray(kind.log_probabilities(r[:, i : i + block]), dtype=float)[rows] for i in range(0, r.shape[1], block)
    ]
    joined: np.ndarray = np.concatenate(parts, axis=2)
    return joined


def correction_rows(r: np.ndarray, rows: Sequence[int]) -> np.ndarray:
    """Rows ``rows`` (L, N, M) of the correction's dense log probabilities
    (``inquire_opt.core.response.correction_log_probabilities``, (N, N, M)) without the
    other N - L: ``log P(c | q, w) = s_qc - logsumexp_c s_qc``, ``s_qc = -log(1 + exp(R_q - R_c))``.
    The dense array costs N^2 M entries (27 s per sample set at N = 1000, M = 100)."""
    d = r[np.asarray(rows, dtype=int)][:, None, :] - r[None, :, :]
    s = -np.logaddexp(0.0, d)
    top = s.max(axis=1, keepdims=True)
    out: np.ndarray = s - (top + np.log(np.exp(s - top).sum(axis=1, keepdims=True)))
    return out


def query_log_probabilities(agent: InquireAgent, query: Query, omega: np.ndarray) -> np.ndarray:
    """``log P(c | query, w)`` as (C, M) for the M rows of ``omega`` (:func:`log_probabilities_of`)."""
    one: np.ndarray = log_probabilities_of(agent, [query], omega)[0]
    return one


def weighted_values(acquisition: str, p: np.ndarray, plogp: np.ndarray, pi: np.ndarray) -> np.ndarray:
    """The acquisition values (L,) of L queries under the M samples weighted by ``pi`` (M,,
    summing to 1), from their choice probabilities ``p`` (L, C, M) and ``plogp`` (L, M), the
    sum over choices of ``P log P`` per sample: the information gain
    ``sum_m pi_m plogp_m - sum_c Pbar log Pbar`` or the volume removed ``1 - sum_c Pbar^2``,
    ``Pbar = p pi``.  With ``pi`` uniform these are the kernels' values (Eq. 9 over M)."""
    bar = p @ pi
    if acquisition == "information-gain":
        return cast(np.ndarray, plogp @ pi - xlogx(bar).sum(axis=1))
    if acquisition == "volume-removal":
        return cast(np.ndarray, 1.0 - np.square(bar).sum(axis=1))
    raise ConfigurationError(
        f"no weighted values for the acquisition {acquisition!r}; known: {', '.join(WEIGHTED_ACQUISITIONS)}"
    )


def fantasy_indices(m: int, log_probabilities: Sequence[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """The rows of one fantasised posterior: a weight vector ``w_s`` drawn uniformly from the
    M samples, one answer per chosen query drawn from ``P(. | q, w_s)`` (its (C, M) log
    probabilities), the M samples reweighted by the likelihood of the answers and resampled
    systematically: M indices into the samples, repeated by weight (sorted)."""
    truth = int(rng.integers(m))
    log_w = np.zeros(m)
    for log_p in log_probabilities:
        p = np.exp(log_p[:, truth] - log_p[:, truth].max())
        choice = int(rng.choice(len(p), p=p / p.sum()))
        log_w += log_p[choice]
    w = np.exp(log_w - log_w.max())
    cumulative = np.cumsum(w / w.sum())
    positions = (rng.random() + np.arange(m)) / m
    rows: np.ndarray = np.minimum(np.searchsorted(cumulative, positions), m - 1)
    return rows


def fantasy_samples(omega: np.ndarray, log_probabilities: Sequence[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """One fantasised posterior as samples: the rows :func:`fantasy_indices` draws of ``omega`` (M, d)."""
    return cast(np.ndarray, omega[fantasy_indices(omega.shape[0], log_probabilities, rng)])


#: the offered ``(state, samples)`` pairs a batch is chosen from
Offered = Sequence[tuple[Any, TrajectorySet]]
#: a pool entry ``[type, set index, values, scores]``
Entry = list[Any]


def _pool(agent: InquireAgent, offered: Offered, rng: Generator, omegas: Sequence[np.ndarray | None]) -> list[Entry]:
    """Entries ``[type, set index, values, scores]``: each offered set's types' values averaged
    over ``omegas`` (None: the belief's samples), and their scores."""
    sums: dict[tuple[int, str], Entry] = {}
    for omega in omegas:
        for j, (state, samples) in enumerate(offered):
            for t, v in agent.type_values(state, samples, rng, omega, exact=True):  # ranked beyond the best
                entry = sums.setdefault((j, t.name), [t, j, np.zeros(len(v))])
                entry[2] += np.asarray(v, dtype=float)
    pool = []
    for t, j, total in sums.values():
        v = total / len(omegas)
        pool.append([t, j, v, np.array(agent.type_score(t.name, v), dtype=float)])
    return pool


def _same_state(a: Any, b: Any) -> bool:
    return a is b or bool(same_array(a, b))


def _pick(
    agent: InquireAgent, offered: Offered, pool: list[Entry], taken: list[tuple[str, int, int]]
) -> tuple[InteractionType, int, int, float, float] | None:
    """The best entry of ``pool`` not in ``taken`` (ties: the earlier entry, the earlier query)."""
    several = len(agent.candidate_types()) > 1
    best: tuple[InteractionType, int, int, float, float] | None = None
    for t, j, v, s in pool:
        s = s.copy()
        for name, tj, k in taken:
            if name == t.name and tj == j:
                s[k] = -math.inf
            if several and name == t.name and t.asks_once_per_state and _same_state(offered[tj][0], offered[j][0]):
                s[:] = -math.inf  # asked from this state already in this batch
        k = int(np.argmax(s))
        if math.isfinite(s[k]) and (best is None or s[k] > best[3]):
            best = (t, j, k, float(s[k]), float(v[k]))
    return best


class _Short:
    """One type's shortlisted queries over one offered sample set: their positions ``ks`` in
    the type's query order, log choice probabilities (L, C, M) under the belief's samples,
    the probabilities and ``sum_c P log P`` per sample (L, M)."""

    def __init__(self, agent: InquireAgent, offered: Offered, entry: Entry, size: int, omega: np.ndarray) -> None:
        t, j, _, s = entry
        order = np.argsort(-s, kind="stable")
        self.t, self.j, self.n = t, j, len(s)
        self.ks = order[np.isfinite(s[order])][:size]
        self.log_p = (
            log_probabilities_of(agent, [t.make_query(int(k), offered[j][1]) for k in self.ks], omega)
            if len(self.ks)
            else np.zeros((0, 1, omega.shape[0]))
        )
        self.p = np.exp(self.log_p)
        self.plogp = np.einsum("lcm,lcm->lm", self.p, np.where(self.p > 0, self.log_p, 0.0))

    def entry(self, agent: InquireAgent, pis: list[np.ndarray]) -> Entry:
        """A pool entry ``[type, set, values, scores]`` of the whole query set: the shortlist's
        values averaged over the weightings ``pis``, every other query at -inf."""
        v = np.mean([weighted_values(agent.acquisition.name, self.p, self.plogp, pi) for pi in pis], axis=0)
        values, scores = np.full(self.n, -math.inf), np.full(self.n, -math.inf)
        values[self.ks] = v
        scores[self.ks] = np.asarray(agent.type_score(self.t.name, v), dtype=float)
        return [self.t, self.j, values, scores]


class _Fantasies:
    """The pools of a conditional batch after its first query: each chosen query's log choice
    probabilities kept, and the pool scored under ``scenarios`` beliefs fantasised after the
    batch's queries so far were answered (over the shortlists of the first pool, or the whole
    pool scored again when there is no shortlist or the acquisition has no weighted values)."""

    def __init__(
        self,
        agent: InquireAgent,
        offered: Offered,
        pool: list[Entry],
        omega: np.ndarray,
        *,
        shortlist: int | None,
        scenarios: int,
    ) -> None:
        self.agent, self.offered, self.omega, self.scenarios = agent, offered, omega, scenarios
        self.log_ps: list[np.ndarray] = []
        self.shorts: dict[tuple[str, int], _Short] | None = None
        if shortlist is not None and agent.acquisition.name in WEIGHTED_ACQUISITIONS:
            self.shorts = {(e[0].name, e[1]): _Short(agent, offered, e, int(shortlist), self.omega) for e in pool}

    def pool_after(self, last: tuple[str, int, int], query: Query, rng: Generator) -> list[Entry]:
        """The pool once ``last`` (type name, set index, query position), the ``query`` chosen
        last, joins the fantasised answers."""
        m = self.omega.shape[0]
        if self.shorts is not None:  # the chosen query is in its shortlist (it was the best there)
            name, j, k = last
            short = self.shorts[(name, j)]
            self.log_ps.append(short.log_p[int(np.flatnonzero(short.ks == k)[0])])
            pis = [np.bincount(fantasy_indices(m, self.log_ps, rng), minlength=m) / m for _ in range(self.scenarios)]
            return [s.entry(self.agent, pis) for s in self.shorts.values()]
        self.log_ps.append(query_log_probabilities(self.agent, query, self.omega))
        fantasies = [fantasy_samples(self.omega, self.log_ps, rng) for _ in range(self.scenarios)]
        return _pool(self.agent, self.offered, rng, fantasies)


def _check_select_batch(
    agent: InquireAgent, offered: Offered, size: int, method: str, scenarios: int, shortlist: int | None
) -> tuple[int, str, int, np.ndarray]:
    """``(size, method, scenarios)`` checked (:func:`check_batch`) and the belief's samples
    (M, d), or a :class:`ConfigurationError` for a bad ``shortlist``, an agent not reset, or
    nothing offered."""
    size, method, scenarios = check_batch(size, method, scenarios)
    if shortlist is not None and (
        isinstance(shortlist, bool) or not isinstance(shortlist, (int, np.integer)) or shortlist < 1
    ):
        raise ConfigurationError(f"shortlist must be a whole number >= 1 or None, got {shortlist!r}")
    if agent.belief is None:
        raise ConfigurationError("call reset(rng) before select_batch()")
    if not offered:
        raise ConfigurationError("a batch is chosen from at least one (state, samples) pair")
    return size, method, scenarios, agent.belief.omega


def _selection(
    agent: InquireAgent, offered: Offered, pool: list[Entry], best: tuple[InteractionType, int, int, float, float]
) -> Selection:
    """The picked ``best`` entry of ``pool`` as a :class:`Selection` whose ``values`` are each
    type's best value in the pool."""
    t, j, k, score, value = best
    values: dict[str, float] = {}
    for et, _, ev, _ in pool:
        values[et.name] = max(values.get(et.name, -math.inf), float(ev.max()))
    query = t.make_query(k, offered[j][1])
    return Selection(query=query, value=value, score=score, values=values, acquisition=agent.acquisition.name)


def select_batch(
    agent: InquireAgent,
    offered: Sequence[tuple[Any, TrajectorySet]],
    size: int,
    rng: np.random.Generator,
    *,
    method: str = "greedy",
    scenarios: int = DEFAULT_SCENARIOS,
    shortlist: int | None = SHORTLIST,
) -> list[tuple[int, Selection]]:
    """``size`` distinct queries from the pooled ``offered`` ``(state, samples)`` pairs by
    ``method`` (see the module docstring); returns ``(index into offered, selection)`` in the
    order chosen.  A selection's ``values`` are the best value of each type in the pool it was
    chosen from (for ``"conditional"``, under the fantasised beliefs).  ``shortlist``: the
    queries per type and set the conditional method re-estimates (None: every query, each
    scenario's samples scoring the whole pool again in float64, as it does for an acquisition
    outside :data:`WEIGHTED_ACQUISITIONS`).  Raises when the pool holds fewer than ``size``
    queries the agent may ask."""
    size, method, scenarios, omega = _check_select_batch(agent, offered, size, method, scenarios, shortlist)
    pool = _pool(agent, offered, rng, [None])
    fantasies = None
    if method == "conditional" and size > 1:
        fantasies = _Fantasies(agent, offered, pool, omega, shortlist=shortlist, scenarios=scenarios)
    taken: list[tuple[str, int, int]] = []
    chosen: list[tuple[int, Selection]] = []
    for b in range(size):
        if fantasies is not None and b > 0:
            pool = fantasies.pool_after(taken[-1], chosen[-1][1].query, rng)
        best = _pick(agent, offered, pool, taken)
        if best is None:
            raise ConfigurationError(
                f"{agent.name}: a batch of {size} needs {size} distinct queries; the "
                f"{len(offered)} offered sample set(s) hold only {b} it may ask"
            )
        t, j, k, _, _ = best
        taken.append((t.name, j, k))
        chosen.append((j, _selection(agent, offered, pool, best)))
    return chosen
