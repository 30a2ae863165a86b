"""The oracle's common sample sets T': shared by a run's agents, independent across queries."""

from __future__ import annotations

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.domain import make_domain
from inquire_opt.core.interactions import get_interaction
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.experiment import Unit, run_unit
from inquire_opt.running.seeds import rng_for
from inquire_opt.teachers.oracle import CommonSamples, OracleTeacher

SMALL = dict(n_trajectories=40, n_weights=12, n_queries=4, runs=1, n_test_states=2)


class Counting:
    """A domain wrapper that counts sample_trajectories calls."""

    def __init__(self, domain):
        self.inner, self.calls = domain, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def sample_trajectories(self, state, n, rng):
        self.calls += 1
        return self.inner.sample_trajectories(state, n, rng)


def _query(domain, kind, state, rng):
    shown = domain.sample_trajectories(state, 4, rng)
    return get_interaction(kind).make_query(0, shown)


@pytest.fixture()
def lds():
    return make_domain("lds")


def test_every_agents_oracle_sees_the_same_set_at_a_query(lds):
    state = lds.random_state(np.random.default_rng(0))
    w = lds.random_weights(np.random.default_rng(1))
    demos = []
    for agent_seed in (10, 11):  # two agents: their own rngs differ, the run's key does not
        oracle = OracleTeacher(lds, w, n_trajectories=50, resample="query")
        oracle.share_samples(CommonSamples(7, (6, 0, 0)))
        q = _query(lds, "demonstration", state, np.random.default_rng(agent_seed))
        demos.append([oracle.answer(q, np.random.default_rng(agent_seed)).controls for _ in range(3)])
    for k in range(3):
        assert np.array_equal(demos[0][k], demos[1][k])
    # and with resample="query" one oracle's sets are independent draws from query to query,
    # even from one state
    assert not np.array_equal(demos[0][0], demos[0][1])
    # each is the uniform set of its own seed-tree key, the domain's own sampler
    expected = lds.sample_trajectories(state, 50, rng_for(7, 6, 0, 0, 2, 0, 0))
    assert np.array_equal(demos[0][1], expected[int(np.argmax(expected.phi @ w))].controls)


def test_purposes_and_rounds_draw_different_sets(lds):
    common = CommonSamples(3, (6, 1, 2))
    state = lds.random_state(np.random.default_rng(0))
    sets = [
        common.draw(lds, state, 30, 1, p, r).controls
        for p, r in (("demonstration", 0), ("binary", 0), ("correction", 0), ("correction", 1))
    ]
    for i in range(len(sets)):
        for j in range(i):
            assert not np.array_equal(sets[i], sets[j])


def test_the_cache_shares_draws_and_never_changes_them(lds):
    counting = Counting(lds)
    state = lds.random_state(np.random.default_rng(0))
    cache: dict = {}
    a = CommonSamples(3, (6, 0, 0), cache=cache, max_bytes=10**9).draw(counting, state, 30, 1, "binary")
    b = CommonSamples(3, (6, 0, 0), cache=cache, max_bytes=10**9).draw(counting, state, 30, 1, "binary")
    assert counting.calls == 1 and a is b
    c = CommonSamples(3, (6, 0, 0)).draw(counting, state, 30, 1, "binary")  # no cache: drawn again, equal
    assert counting.calls == 2 and np.array_equal(a.controls, c.controls) and np.array_equal(a.phi, c.phi)
    # another state under the same key is not served from the cache
    other = lds.random_state(np.random.default_rng(5))
    d = CommonSamples(3, (6, 0, 0), cache=cache, max_bytes=10**9).draw(counting, other, 30, 1, "binary")
    assert counting.calls == 3 and not np.array_equal(d.phi, a.phi)
    # sets bigger than max_bytes are not kept
    small: dict = {}
    CommonSamples(3, (6, 0, 0), cache=small, max_bytes=100).draw(counting, state, 30, 1, "binary")
    assert small == {}


def test_records_are_the_same_with_or_without_the_shared_sets():
    config = io.ExperimentConfig(
        domain="lds", static_state=True, seed=4, agents=("demo-only", "dempref", "corrections-only"), **SMALL
    ).resolve()
    domain = Counting(config.make_domain())
    cache: dict = {}
    shared = [run_unit(config, Unit(a, 0, 0), domain=domain, oracle_samples=cache)[0] for a in config.agents]
    calls_shared = domain.calls
    domain.calls = 0
    alone = [run_unit(config, Unit(a, 0, 0), domain=domain)[0] for a in config.agents]
    assert shared == alone
    # one T' per purpose for the static state: DemPref's demonstrations came from demo-only's set
    assert calls_shared == domain.calls - 1
    assert cache  # and kept the oracle's sets of the run


def test_the_oracle_without_common_sets_draws_from_its_rng(lds):
    w = lds.random_weights(np.random.default_rng(1))
    state = lds.random_state(np.random.default_rng(0))
    q = _query(lds, "binary", state, np.random.default_rng(2))
    oracle = OracleTeacher(lds, w, n_trajectories=40, resample="query")
    assert oracle.common is None
    fresh = lds.sample_trajectories(state, 40, np.random.default_rng(9)).phi @ w
    expected = bool(np.mean(fresh <= float(q.trajectories.phi[0] @ w)) >= 0.75)
    assert oracle.answer(q, np.random.default_rng(9)) is expected


@pytest.mark.parametrize("common", [False, True])
def test_by_default_a_state_asked_again_gets_the_same_set(lds, common):
    """The paper's T' is "resampled for each query state" (Appendix B.2): the same state gets
    the same set for every purpose and round, a new state a new one; with or without the
    run's common sets, and the first visit's set is the one a fresh oracle draws."""
    w = lds.random_weights(np.random.default_rng(1))
    g = np.random.default_rng(0)
    a, b = lds.random_state(g), lds.random_state(g)

    def oracle():
        o = OracleTeacher(lds, w, n_trajectories=50)
        if common:
            o.share_samples(CommonSamples(7, (6, 0, 0)))
        return o

    o, rng = oracle(), np.random.default_rng(5)
    demo = [o.answer(_query(lds, "demonstration", s, g), rng).controls for s in (a, a, b, a)]
    assert np.array_equal(demo[0], demo[1]) and np.array_equal(demo[0], demo[3])
    assert not np.array_equal(demo[0], demo[2])
    threshold = [o.own_samples(_query(lds, "binary", s, g), "binary", rng).phi for s in (a, b, a)]
    assert np.array_equal(threshold[0], threshold[2]) and not np.array_equal(threshold[0], threshold[1])
    assert not np.array_equal(
        o.own_samples(_query(lds, "binary", a, g), "correction", rng, attempt=1).phi,
        o.own_samples(_query(lds, "binary", a, g), "correction", rng, attempt=0).phi,
    )
    # another oracle with the same stream (or the same run's sets) starts from the same set
    again = oracle().answer(_query(lds, "demonstration", a, g), np.random.default_rng(5)).controls
    assert np.array_equal(again, demo[0])


def test_resample_must_be_known(lds):
    with pytest.raises(ConfigurationError, match="resample must be one of state, query"):
        OracleTeacher(lds, lds.random_weights(np.random.default_rng(1)), resample="always")
