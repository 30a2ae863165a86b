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
  the best of the pool; each further query is the best of the pool under the belief as it
  would be after the queries already in the batch were answered: ``scenarios`` times, a
  weight vector ``w_s`` is drawn from the belief's samples, an answer to every chosen query
  is drawn from the learner's own response model at ``w_s`` (the type's
  :meth:`~inquire_opt.core.interactions.InteractionType.query_log_probabilities`), the M
  samples are reweighted by the likelihood of those answers and resampled (systematic
  resampling), and the pool's gains are computed under the resampled samples; the gains are
  averaged over the scenarios.  A query whose answer the batch already implies thus gains
  little, and the batch spreads over what is still unknown.  This is the greedy
  maximisation of the batch's joint information gain (submodular for a fixed belief:
  Krause and Guestrin's greedy mutual information), with the conditional term estimated by
  fantasised answers as batch Bayesian optimisation does (BoTorch's fantasy models);
  APReL's batch methods (greedy, medoids, boundary medoids, successive elimination, DPP)
  are its reference for preferences, where they buy diversity through the feature
  differences of the pairs instead.  Its cost: B pooled scorings times ``scenarios``, where
  greedy needs one.

A batch holds no query twice; a type asked once per state (a demonstration, for an agent
asking several types) is asked once per state per batch.  With B = 1 both methods are the
agent's own :meth:`~inquire_opt.learning.agents.InquireAgent.select`, and the experiment then
calls it directly: records are the sequential agent's.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from inquire_opt._arrays import same_array
from inquire_opt.acquisition.information_gain import reward_matrix
from inquire_opt.core.interactions import InteractionType
from inquire_opt.core.types import Query, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import InquireAgent, Selection
from inquire_opt.learning.asking import BATCH_METHODS, DEFAULT_SCENARIOS, check_batch

__all__ = ["BATCH_METHODS", "DEFAULT_SCENARIOS", "select_batch", "query_log_probabilities", "fantasy_samples",
           "check_batch"]

#: the most entries a generic dense log-probability block may hold (its columns are split to fit)
BLOCK_ENTRIES = 1 << 22


def query_log_probabilities(agent: InquireAgent, query: Query, omega: np.ndarray) -> np.ndarray:
    """``log P(c | query, w)`` as (C, M) for the M rows of ``omega``, by the query's type at the
    agent's beta for it.  A type without its own per-query method is computed from its dense
    (Q, C, M) array in blocks of weight columns (at most :data:`BLOCK_ENTRIES` entries each;
    every column depends on its own weight vector alone)."""
    kind = query.kind
    samples = query.samples if query.samples is not None else query.trajectories
    r = agent.betas.rewards(kind.name, reward_matrix(samples.phi, omega, agent.beta))
    if type(kind).query_log_probabilities is not InteractionType.query_log_probabilities:
        return np.asarray(kind.query_log_probabilities(query, r), dtype=float)
    n = r.shape[0]
    block = max(1, BLOCK_ENTRIES // max(1, kind.num_queries(n) * n))
    parts = [np.asarray(kind.query_log_probabilities(query, r[:, i:i + block]), dtype=float)
             for i in range(0, r.shape[1], block)]
    return np.concatenate(parts, axis=1)


def fantasy_samples(omega: np.ndarray, log_probabilities: Sequence[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """One fantasised posterior: a weight vector ``w_s`` drawn uniformly from ``omega`` (M, d),
    one answer per chosen query drawn from ``P(. | q, w_s)`` (its (C, M) log probabilities),
    the M samples reweighted by the likelihood of the answers and resampled systematically
    (M rows of ``omega``, repeated by weight)."""
    m = omega.shape[0]
    truth = int(rng.integers(m))
    log_w = np.zeros(m)
    for log_p in log_probabilities:
        p = np.exp(log_p[:, truth] - log_p[:, truth].max())
        choice = int(rng.choice(len(p), p=p / p.sum()))
        log_w += log_p[choice]
    w = np.exp(log_w - log_w.max())
    cumulative = np.cumsum(w / w.sum())
    positions = (rng.random() + np.arange(m)) / m
    return omega[np.minimum(np.searchsorted(cumulative, positions), m - 1)]


def _pool(agent: InquireAgent, offered, rng, omegas: list) -> list[list]:
    """Entries ``[type, set index, values, scores]``: each offered set's types' values averaged
    over ``omegas`` (None: the belief's samples), and their scores."""
    sums: dict[tuple[int, str], list] = {}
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


def _same_state(a, b) -> bool:
    return a is b or same_array(a, b)


def _pick(agent: InquireAgent, offered, pool: list[list], taken: list[tuple[str, int, int]]):
    """The best entry of ``pool`` not in ``taken`` (ties: the earlier entry, the earlier query)."""
    several = len(agent.candidate_types()) > 1
    best = None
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


def select_batch(agent: InquireAgent, offered: Sequence[tuple[Any, TrajectorySet]], size: int,
                 rng: np.random.Generator, *, method: str = "greedy",
                 scenarios: int = DEFAULT_SCENARIOS) -> list[tuple[int, Selection]]:
    """``size`` distinct queries from the pooled ``offered`` ``(state, samples)`` pairs by
    ``method`` (see the module docstring); returns ``(index into offered, selection)`` in the
    order chosen.  A selection's ``values`` are the best value of each type in the pool it was
    chosen from (for ``"conditional"``, under the fantasised beliefs).  Raises when the pool
    holds fewer than ``size`` queries the agent may ask."""
    size, method, scenarios = check_batch(size, method, scenarios)
    if agent.belief is None:
        raise ConfigurationError("call reset(rng) before select_batch()")
    if not offered:
        raise ConfigurationError("a batch is chosen from at least one (state, samples) pair")
    omega = agent.belief.omega
    taken: list[tuple[str, int, int]] = []
    chosen: list[tuple[int, Selection]] = []
    log_ps: list[np.ndarray] = []
    pool = _pool(agent, offered, rng, [None])
    for b in range(size):
        if method == "conditional" and b > 0:
            log_ps.append(query_log_probabilities(agent, chosen[-1][1].query, omega))
            pool = _pool(agent, offered, rng, [fantasy_samples(omega, log_ps, rng) for _ in range(scenarios)])
        best = _pick(agent, offered, pool, taken)
        if best is None:
            raise ConfigurationError(f"{agent.name}: a batch of {size} needs {size} distinct queries; the "
                                     f"{len(offered)} offered sample set(s) hold only {b} it may ask")
        t, j, k, score, value = best
        values = {}
        for et, _, ev, _ in pool:
            values[et.name] = max(values.get(et.name, -math.inf), float(ev.max()))
        taken.append((t.name, j, k))
        chosen.append((j, Selection(query=t.make_query(k, offered[j][1]), value=value, score=score, values=values,
                                    acquisition=agent.acquisition.name)))
    return chosen
