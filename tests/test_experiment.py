import math

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.metrics import distance, performance
from inquire_opt.reporting.curves import auc_table, cost_auc
from inquire_opt.running.experiment import RECORD_FIELDS
from inquire_opt.running.records import QUERY_FIELDS

SMALL = dict(n_trajectories=40, n_weights=12, n_queries=4, runs=2, n_test_states=3)


def _records(**kw):
    records, timings = io.run_experiment(io.ExperimentConfig(**{**SMALL, **kw}))
    return records, timings


def test_same_seed_gives_identical_records():
    a, _ = _records(seed=3)
    b, _ = _records(seed=3)
    assert a == b
    assert len(a) == 4 * 2 * (4 + 1)  # 4 agents x 2 runs x (K + 1) indices
    # intended change: records now also hold what was asked and learned (QUERY_FIELDS)
    assert set(a[0]) == set(RECORD_FIELDS) | set(QUERY_FIELDS)


def test_different_seed_gives_different_records():
    a, _ = _records(seed=3)
    b, _ = _records(seed=4)
    assert [r["distance"] for r in a] != [r["distance"] for r in b]


def test_agents_do_not_change_each_others_records():
    both, _ = _records(seed=5, agents=("inquire", "binary-only"))
    alone, _ = _records(seed=5, agents=("binary-only",))
    assert [r for r in both if r["agent"] == "binary-only"] == alone


def test_records_are_consistent():
    records, timings = _records(seed=6)
    assert len(timings) == 8
    for r in records:
        assert 0 <= r["distance"] <= 1
        assert r["above_optimum"] == 0  # parameter estimation optimises exactly
        if r["query"] == 0:
            assert r["interaction"] == "" and r["cumulative_cost"] == 0
        else:
            assert r["cost"] == io.PAPER_COSTS[r["interaction"]]
    single = {"preferences-only": "preference", "corrections-only": "correction", "binary-only": "binary"}
    for r in records:
        if r["agent"] in single and r["query"] > 0:
            assert r["interaction"] == single[r["agent"]]
        if r["agent"] == "inquire" and r["query"] > 0:
            assert r["interaction"] in ("preference", "correction", "binary")  # no demonstrations here


def test_metric_definitions():
    assert distance([1, 0], [0, 1]) == pytest.approx(0.5)
    assert distance([1, 0], [2, 0]) == 0.0
    assert distance([1, 0], [-1, 0]) == pytest.approx(1.0)
    np.testing.assert_allclose(performance([0.0, 1.0], [-1.0, -1.0], [1.0, 1.0]), [0.5, 1.0])
    with pytest.raises(ValueError):
        performance([0.0], [1.0], [1.0])


def _fake(agent, run, dist, costs):
    cum = np.cumsum([0] + costs)
    return [
        {"agent": agent, "task": 0, "run": run, "query": k, "distance": d, "performance": 1 - d, "cumulative_cost": c}
        for k, (d, c) in enumerate(zip(dist, cum))
    ]


def test_auc_is_the_sum_of_the_mean_curve_over_k_plus_one_points():
    recs = _fake("a", 0, [0.5, 0.3, 0.1], [5, 5]) + _fake("a", 1, [0.5, 0.1, 0.1], [5, 5])
    table = auc_table(recs)
    assert table["a"]["distance"] == pytest.approx(0.5 + 0.2 + 0.1)
    assert table["a"]["performance"] == pytest.approx(0.5 + 0.8 + 0.9)


def test_cost_auc_steps_at_integer_costs_to_200():
    # costs 0, 20, 40: distance 0.5 on [0, 20), 0.25 on [20, 40), 0.1 from 40 to 200
    recs = _fake("a", 0, [0.5, 0.25, 0.1], [20, 20])
    assert cost_auc(recs)["a"] == pytest.approx(20 * 0.5 + 20 * 0.25 + 161 * 0.1)
    # a second run averaged in point by point
    recs += _fake("a", 1, [0.5, 0.5, 0.5], [20, 20])
    assert cost_auc(recs)["a"] == pytest.approx((20 * 0.5 + 20 * 0.25 + 161 * 0.1 + 201 * 0.5) / 2)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(n_trajectories=1), "N"),
        (dict(n_weights=0), "M"),
        (dict(n_queries=0), "K"),
        (dict(runs=0), "runs"),
        (dict(costs={"binary": 1.0}), "> 1"),
        (dict(costs={"binary": -3}), "> 1"),
        (dict(domain="lunar"), "unknown domain"),
        (dict(agents=("demo-only",)), "does not offer"),
        (dict(agents=("inquire", "inquire")), "twice"),
        (dict(static_state=True), "no state"),
        (dict(beta=math.inf), "beta"),
        (dict(seed=-1), "seed"),
    ],
)
def test_bad_configuration_is_rejected(kw, match):
    with pytest.raises(io.ConfigurationError, match=match):
        io.ExperimentConfig(**{**SMALL, **kw}).resolve()
