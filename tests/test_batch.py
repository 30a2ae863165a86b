"""Batch queries: B distinct queries, B = 1 is the sequential agent, one update per batch, the fantasised posterior."""

from __future__ import annotations

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.types import SKIP
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import SampleSizes, make_agent
from inquire_opt.learning.batch import fantasy_samples, query_log_probabilities, select_batch
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import run_experiment

COSTS = {"demonstration": 20.0, "preference": 10.0, "correction": 15.0, "binary": 5.0}


def _agent(name="inquire", domain="lds", n=16, m=10, seed=0, **options):
    d = io.make_domain(domain)
    agent = make_agent(name, d, costs=COSTS, sizes=SampleSizes(n_trajectories=n, n_weights=m), **options)
    rng = np.random.default_rng(seed)
    agent.reset(rng)
    return d, agent, rng


def _offered(domain, n, count, rng, *, static):
    state = domain.random_state(rng)
    states = [state] * count if static else [domain.random_state(rng) for _ in range(count)]
    return [(s, domain.sample_trajectories(s, n, rng)) for s in states]


def _key(selection):
    return selection.query.interaction, selection.query.index


@pytest.mark.parametrize("method", ["greedy", "conditional"])
@pytest.mark.parametrize("static", [True, False])
def test_batch_methods_return_b_distinct_queries(method, static):
    domain, agent, rng = _agent(type_options={"repeat_demonstrations": False})  # a state is demonstrated once
    offered = _offered(domain, 16, 5, rng, static=static)
    chosen = select_batch(agent, offered, 5, rng, method=method)
    assert len(chosen) == 5
    keys = [(j, *_key(s)) for j, s in chosen]
    assert len(set(keys)) == 5  # no query twice
    demos = [j for j, s in chosen if s.query.interaction == "demonstration"]
    assert len({id(offered[j][0]) for j in demos}) == len(demos)  # a demonstration once per state
    for j, s in chosen:
        assert s.query.samples is offered[j][1]
        assert s.score == pytest.approx(s.value / np.log(COSTS[s.query.interaction])) or agent.costs is None


def test_greedy_is_the_b_best_of_the_pool():
    domain, agent, rng = _agent(name="preferences-only")
    offered = _offered(domain, 12, 1, rng, static=True)
    state, samples = offered[0]
    ((kind, values),) = [(t, np.array(v)) for t, v in agent.type_values(state, samples, rng)]
    best = np.argsort(-values, kind="stable")[:4]
    chosen = select_batch(agent, offered, 4, rng, method="greedy")
    assert [s.query.index for _, s in chosen] == [kind.make_query(int(k), samples).index for k in best]
    assert [s.value for _, s in chosen] == pytest.approx(values[best].tolist())


@pytest.mark.parametrize("method", ["greedy", "conditional"])
@pytest.mark.parametrize("name", ["inquire", "inquire-weighted", "inquire-answers", "dempref"])
def test_a_batch_of_one_is_the_sequential_selection(method, name):
    domain, agent, rng = _agent(name=name, seed=3)
    offered = _offered(domain, 16, 1, rng, static=True)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    want = agent.select(offered[0][0], rng_a, samples=offered[0][1])
    ((j, got),) = select_batch(agent, offered, 1, rng_b, method=method)
    assert j == 0 and _key(got) == _key(want) and got.value == want.value and got.score == pytest.approx(want.score)
    assert got.values == want.values


def _tiny(**kw) -> ExperimentConfig:
    base = dict(
        domain="lds",
        n_trajectories=20,
        n_weights=10,
        n_queries=6,
        runs=1,
        n_test_states=1,
        seed=2,
        agents=("inquire", "inquire-weighted"),
    )
    return ExperimentConfig(**{**base, **kw})


def test_b_equal_one_gives_exactly_the_sequential_records():
    plain, plain_timings = run_experiment(_tiny())
    for method in ("greedy", "conditional"):
        records, timings = run_experiment(_tiny(asking={"batch": 1, "batch_method": method}))
        assert records == plain
        assert [t["select_seconds"] > 0 for t in timings] == [True, True]


@pytest.mark.parametrize("method", ["greedy", "conditional"])
def test_a_batch_is_learned_at_once_and_recorded_with_its_index(method):
    records, timings = run_experiment(
        _tiny(asking={"batch": 4, "batch_method": method}, static_state=True, agents=("inquire",))
    )
    rows = records[1:]
    assert [r["batch"] for r in rows] == [1, 1, 1, 1, 2, 2]  # K = 6: a batch of 4, then of 2
    assert all(1 <= r["batch_set"] <= 6 for r in rows)
    assert [r["batch_set"] <= 4 for r in rows] == [True] * 4 + [False] * 2  # from the batch's own states' sets
    # the belief changes once per batch: within a batch, the records before its last show the earlier belief
    assert [r["w_mean"] for r in rows[:3]] == [records[0]["w_mean"]] * 3 and rows[3]["w_mean"] != records[0]["w_mean"]
    assert rows[4]["w_mean"] == rows[3]["w_mean"] and rows[5]["w_mean"] != rows[3]["w_mean"]
    seen = [(r["batch"], r["interaction"], r["batch_set"], str(r["shown"])) for r in rows]
    assert len(set(seen)) == len(seen)
    assert len(timings[0]["query_update_seconds"]) == 6 and timings[0]["query_update_seconds"][0] == 0.0


def test_learn_many_updates_once_and_a_batch_of_skips_changes_no_belief():
    domain, agent, rng = _agent(name="preferences-only")
    offered = _offered(domain, 12, 1, rng, static=True)
    chosen = select_batch(agent, offered, 3, rng)
    before = agent.belief
    assert agent.learn_many([(s.query, SKIP) for _, s in chosen], rng) is before and len(agent.skips) == 3
    after = agent.learn_many([(s.query, 0) for _, s in chosen], rng)
    assert after is not before and len(agent.feedback) == 3


def test_fantasy_keeps_only_the_samples_that_agree_with_a_certain_answer():
    omega = np.array([[1.0, 0.0], [0.9, 0.1], [0.0, 1.0], [-0.1, 1.0]])
    certain = np.log(np.array([[1.0, 1.0, 1e-300, 1e-300], [1e-300, 1e-300, 1.0, 1.0]]))  # (C = 2, M = 4)
    for seed in range(6):
        rows = fantasy_samples(omega, [certain], np.random.default_rng(seed))
        assert rows.shape == omega.shape
        kept = {int(np.flatnonzero(np.all(omega == r, axis=1))[0]) for r in rows}
        assert kept <= {0, 1} or kept <= {2, 3}
    assert np.array_equal(
        np.sort(fantasy_samples(omega, [], np.random.default_rng(0)), axis=0), np.sort(omega, axis=0)
    )  # no answers: every sample once (systematic resampling)


def test_per_query_log_probabilities_in_column_blocks_equal_the_dense_definition(monkeypatch):
    domain, agent, rng = _agent(n=9, m=7)
    samples = domain.sample_trajectories(domain.random_state(rng), 9, rng)
    import inquire_opt.learning.batch as batch

    monkeypatch.setattr(batch, "BLOCK_ENTRIES", 200)  # 9 * 9 entries per column: blocks of 2 columns
    r = io.reward_matrix(samples.phi, agent.belief.omega, agent.beta)
    for name, q in (("correction", 4), ("binary", 2), ("demonstration", 0), ("preference", 5)):
        kind = io.get_interaction(name)
        got = query_log_probabilities(agent, kind.make_query(q, samples), agent.belief.omega)
        assert np.allclose(got, kind.log_probabilities(r)[q], atol=1e-12)


def test_bad_batches_are_refused():
    with pytest.raises(ConfigurationError, match="batch size"):
        _tiny(asking={"batch": 0}).resolve()
    with pytest.raises(ConfigurationError, match="batch method"):
        _tiny(asking={"batch": 2, "batch_method": "dpp"}).resolve()
    with pytest.raises(ConfigurationError, match="one question at a time"):
        run_experiment(_tiny(asking={"batch": 2}, agents=("inquire-s4",)))
    domain, agent, rng = _agent(name="demo-only")
    offered = _offered(domain, 8, 1, rng, static=True)
    with pytest.raises(ConfigurationError, match="a batch of 2 needs 2 distinct queries"):
        select_batch(agent, offered, 2, rng)


@pytest.mark.parametrize("acquisition", ["information-gain", "volume-removal"])
def test_weighted_values_are_the_kernels_values_over_the_resampled_rows(acquisition):
    from inquire_opt.learning.batch import fantasy_indices, log_probabilities_of, weighted_values

    domain, agent, rng = _agent(n=9, m=12, acquisition=acquisition)
    samples = domain.sample_trajectories(domain.random_state(rng), 9, rng)
    omega = agent.belief.omega
    answered = query_log_probabilities(agent, io.get_interaction("preference").make_query(3, samples), omega)
    idx = fantasy_indices(12, [answered], np.random.default_rng(1))
    assert len(set(idx.tolist())) < 12  # some rows drawn twice: the weights are not uniform
    pi = np.bincount(idx, minlength=12) / 12
    for name in ("preference", "correction", "binary", "demonstration"):
        kind = io.get_interaction(name)
        queries = [kind.make_query(q, samples) for q in range(kind.num_queries(9))]
        log_p = log_probabilities_of(agent, queries, omega)
        p = np.exp(log_p)
        plogp = np.einsum("lcm,lcm->lm", p, log_p)
        for weights, rows in ((np.full(12, 1 / 12), omega), (pi, omega[idx])):
            want = agent.acquisition.dense(kind, io.reward_matrix(samples.phi, rows, agent.beta))
            assert np.allclose(weighted_values(acquisition, p, plogp, weights), want, atol=1e-12), name


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_shortlist_of_every_query_chooses_the_batch_of_the_pooled_rescoring(seed):
    domain, agent, rng = _agent(name="inquire-weighted", n=10, m=8, seed=seed)
    offered = _offered(domain, 10, 3, rng, static=False)
    every = select_batch(
        agent, offered, 4, np.random.default_rng(7), method="conditional", scenarios=3, shortlist=10**6
    )
    pooled = select_batch(
        agent, offered, 4, np.random.default_rng(7), method="conditional", scenarios=3, shortlist=None
    )
    assert [(j, _key(s)) for j, s in every] == [(j, _key(s)) for j, s in pooled]
    assert [s.value for _, s in every] == pytest.approx([s.value for _, s in pooled], abs=1e-9)
    short = select_batch(agent, offered, 4, np.random.default_rng(7), method="conditional", scenarios=3, shortlist=2)
    assert _key(short[0][1]) == _key(every[0][1])  # the first query is the pool's best either way
    with pytest.raises(ConfigurationError, match="shortlist must be"):
        select_batch(agent, offered, 2, rng, method="conditional", shortlist=0)


def test_correction_rows_are_rows_of_the_dense_definition():
    from inquire_opt.core.response import correction_log_probabilities
    from inquire_opt.learning.batch import correction_rows

    r = np.random.default_rng(0).normal(scale=8.0, size=(11, 6))
    assert np.allclose(correction_rows(r, [7, 0, 3]), correction_log_probabilities(r)[[7, 0, 3]], atol=1e-13)
