"""Stopping rules: each stops where a hand-computed case says; records and curves of runs of different lengths."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from inquire_opt.core.types import Belief
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.stopping import Stopping, StopRule, canonical_stops, gaussian_kl, parse_stop
from inquire_opt.reporting.curves import auc_table, query_matrix, units
from inquire_opt.running.config import CampaignConfig, Condition, ExperimentConfig
from inquire_opt.running.experiment import run_experiment
from inquire_opt.running.seeds import rng_for

COSTS = {"demonstration": 20.0, "preference": 10.0, "correction": 15.0, "binary": 5.0}


def _tiny(**kw) -> ExperimentConfig:
    base = dict(
        domain="lds", n_trajectories=24, n_weights=12, n_queries=6, runs=1, n_test_states=1, seed=4, agents=("inquire",)
    )
    return ExperimentConfig(**{**base, **kw})


def _without_stop(records):
    return [{k: v for k, v in r.items() if k != "stop"} for r in records]


# ------------------------------------------------------------------ the rules on their own
def test_rules_parse_to_canonical_text_and_bad_rules_are_refused():
    assert parse_stop("value=0.010") == StopRule("value", 0.01)
    assert canonical_stops(["kl=0.5,patience=2", "budget=150"]) == ("kl=0.5,patience=2", "budget=150")
    assert canonical_stops("spread=0.1") == ("spread=0.1,patience=3",)
    for bad, words in [
        ("gain=1", "unknown stopping rule"),
        ("value", "KIND=THRESHOLD"),
        ("value=-1", ">= 0"),
        ("value=x", "not a number"),
        ("kl=1,patience=0", "patience"),
        ("value=1,patience=2", "no patience"),
        ("kl=1,wait=2", "unknown part"),
    ]:
        with pytest.raises(ConfigurationError, match=words):
            parse_stop(bad)
    with pytest.raises(ConfigurationError, match="twice"):
        canonical_stops(["value=1", "value=2"])


def test_value_rule_by_hand():
    cost = COSTS.__getitem__
    values = {"preference": 0.3, "binary": 0.1}  # per unit cost: 0.03 and 0.02
    assert Stopping(["value=0.025"]).before(values, lambda t: 1.0, cost, 10.0, 0.0) is None
    stop = Stopping(["value=0.031"])
    assert stop.before(values, lambda t: 1.0, cost, 10.0, 0.0) == "value" and stop.reason == "value"
    assert stop.measures["value"] == pytest.approx(0.03)
    # with answer probabilities: preference 0.5 * 0.3 / 10 = 0.015 < binary 0.02 < 0.025
    assert (
        Stopping(["value=0.025"]).before(values, {"preference": 0.5, "binary": 1.0}.__getitem__, cost, 10.0, 0.0)
        == "value"
    )
    # a later question of a batch (values None) is not judged by value
    assert Stopping(["value=1"]).before(None, lambda t: 1.0, cost, 10.0, 0.0) is None


def test_budget_rule_by_hand():
    stop = Stopping(["budget=50"])
    probability, cost = (lambda t: 1.0), COSTS.__getitem__
    assert stop.before({}, probability, cost, 15.0, 30.0) is None  # 45 <= 50
    assert stop.before({}, probability, cost, 15.0, 45.0) == "budget"  # 60 > 50


def test_gaussian_kl_by_hand():
    eps = 1e-4
    before, after = np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([[0.0, 1.0], [-1.0, 0.0]])
    # before: mean (.5, .5), variance .5 along (1, -1) and 0 along (1, 1); after: the mean (-.5, .5), variance .5
    # along (1, 1); the mean moves by (-1, 0), i.e. -1/sqrt(2) along each axis of before's eigenbasis
    want = 0.5 * (eps / (0.5 + eps) + (0.5 + eps) / eps + 0.5 / (0.5 + eps) + 0.5 / eps - 2)
    assert gaussian_kl(after, before, ridge=eps) == pytest.approx(want, rel=1e-9)
    assert gaussian_kl(before, before) == pytest.approx(0.0, abs=1e-12)


def _belief(rows) -> Belief:
    rows = np.asarray(rows, dtype=float)
    return Belief(omega=rows, w_hat=rows.mean(axis=0) + 1e-9)


def test_belief_rules_count_answered_questions_only():
    wide = _belief([[1, 0], [0, 1], [-1, 0.1]])
    narrow = _belief([[1, 0.01], [1, -0.01], [1, 0.0]])
    assert narrow.spread < 0.1 < wide.spread
    stop = Stopping(["spread=0.1,patience=2"])
    stop.start(wide)
    assert stop.after(narrow, True) is None  # one below
    assert stop.after(narrow, False) is None  # a skip: neither counts nor resets
    assert stop.after(narrow, True) == "spread"
    stop = Stopping(["spread=0.1,patience=2"])
    stop.start(wide)
    assert [stop.after(b, True) for b in (narrow, wide, narrow)] == [None, None, None]  # reset by the wide one
    kl = Stopping(["kl=1e-6,patience=2"])
    kl.start(narrow)
    assert kl.after(narrow, True) is None and kl.after(narrow, True) == "kl"  # the belief did not move twice


# ------------------------------------------------------------------ in a learning run
def test_budget_stops_before_the_question_that_would_exceed_it():
    plain, _ = run_experiment(_tiny(agents=("corrections-only",)))
    records, timings = run_experiment(_tiny(agents=("corrections-only",), asking={"stop": ["budget=50"]}))
    assert [r["cumulative_cost"] for r in records] == [0.0, 15.0, 30.0, 45.0]  # a 4th would cost 60 > 50
    assert records[-1]["stop"] == "budget" and "stop" not in records[-2]
    assert _without_stop(records) == plain[:4]
    assert timings[0]["stop_reason"] == "budget" and timings[0]["stop_query"] == 3


@pytest.mark.parametrize("agent", ["inquire", "inquire-weighted"])
def test_value_rule_stops_where_the_recorded_values_say(agent):
    plain, _ = run_experiment(_tiny(agents=(agent,)))
    ratios = [max(r[f"value_{t}"] / COSTS[t] for t in COSTS if f"value_{t}" in r) for r in plain[1:]]
    threshold = sorted(ratios)[len(ratios) // 2]  # stops somewhere in the middle of the run
    k = next(i for i, x in enumerate(ratios, start=1) if x < threshold)  # not asked: query k
    records, timings = run_experiment(_tiny(agents=(agent,), asking={"stop": [f"value={threshold!r}"]}))
    assert len(records) == k and records[-1]["stop"] == "value"
    assert _without_stop(records) == plain[:k]
    assert timings[0]["stop_query"] == k - 1 and timings[0]["stop_value"] == pytest.approx(ratios[k - 1])


def test_spread_rule_stops_where_the_recorded_spreads_say():
    plain, _ = run_experiment(_tiny())
    spreads = [r["spread"] for r in plain]
    threshold, patience = sorted(spreads[1:])[3] + 1e-12, 2
    below = [s < threshold for s in spreads]
    k = next(j for j in range(patience, len(spreads)) if all(below[j - patience + 1 : j + 1]))
    records, _ = run_experiment(_tiny(asking={"stop": [f"spread={threshold!r},patience={patience}"]}))
    assert len(records) == k + 1 and records[-1]["stop"] == "spread"
    assert _without_stop(records) == plain[: k + 1]


def test_kl_rule_stops_where_the_beliefs_of_the_plain_run_say():
    config = _tiny()
    beliefs = [Belief.uniform(8, 12, rng_for(config.seed, 5, 0, 0))]  # every agent's start (key (5, task, run))
    plain, _ = run_experiment(config, on_query=lambda q: beliefs.append(q.belief))
    assert np.allclose(beliefs[0].mean, plain[0]["w_mean"])
    kls = [gaussian_kl(b.omega, a.omega) for a, b in zip(beliefs, beliefs[1:])]
    threshold = sorted(kls)[2] + 1e-9
    below = [x < threshold for x in kls]
    k = next(j for j in range(1, len(kls)) if below[j] and below[j - 1]) + 1  # patience 2: after query k
    records, timings = run_experiment(_tiny(asking={"stop": [f"kl={threshold!r},patience=2"]}))
    assert len(records) == k + 1 and records[-1]["stop"] == "kl"
    assert _without_stop(records) == plain[: k + 1]
    assert timings[0]["stop_kl"] == pytest.approx(kls[k - 1])


def test_a_run_that_asks_all_its_questions_says_so_and_default_records_carry_no_stop():
    records, timings = run_experiment(_tiny(asking={"stop": ["budget=1000"]}))
    assert len(records) == 7 and records[-1]["stop"] == "queries" and timings[0]["stop_query"] == 6
    plain, plain_timings = run_experiment(_tiny())
    assert not any("stop" in r for r in plain) and not any(k.startswith("stop") for k in plain_timings[0])
    assert _without_stop(records) == plain


def test_asking_options_are_checked_and_leave_the_fingerprint_at_the_paper_default():
    with pytest.raises(ConfigurationError, match="unknown asking option"):
        _tiny(asking={"stops": ["value=1"]}).resolve()
    with pytest.raises(ConfigurationError, match="stopping rule"):
        _tiny(asking={"stop": ["value"]}).resolve()
    assert _tiny(asking={"batch": 1, "stop": []}).resolve().asking == {}

    def fingerprint(**base):
        return CampaignConfig(
            (Condition("lds"),), ("inquire",), {"n_trajectories": 20, "n_weights": 8, **base}
        ).fingerprint()

    same = fingerprint()
    assert fingerprint(asking={}) == same and fingerprint(asking={"batch": 1, "batch_method": "conditional"}) == same
    assert fingerprint(asking={"stop": ["value=0.01"]}) != same
    assert json.loads(json.dumps(_tiny(asking={"stop": ["value=0.01"]}).resolve().to_json()))["asking"] == {
        "stop": ["value=0.01"]
    }


# ------------------------------------------------------------------ curves of runs of different lengths
def test_curves_carry_a_stopped_runs_last_value_forward():
    rows = [
        {"agent": "a", "task": 0, "run": 0, "query": q, "distance": d, "performance": 1 - d, "cumulative_cost": 10 * q}
        for q, d in enumerate([0.5, 0.3, 0.1])
    ]  # stopped after 2 queries
    rows += [
        {"agent": "a", "task": 0, "run": 1, "query": q, "distance": d, "performance": 1 - d, "cumulative_cost": 10 * q}
        for q, d in enumerate([0.5, 0.4, 0.3, 0.2, 0.2])
    ]
    unit_map = units(rows, ("distance",), condition=False)[("", "a")]
    assert query_matrix(unit_map, "distance").tolist() == [[0.5, 0.3, 0.1, 0.1, 0.1], [0.5, 0.4, 0.3, 0.2, 0.2]]
    auc = auc_table(rows, max_cost=40)["a"]
    assert auc["distance"] == pytest.approx(0.5 + 0.35 + 0.2 + 0.15 + 0.15)
    # cost: run 0 holds 0.1 from cost 20 on; run 1 steps at 10, 20, 30, 40
    want = sum(
        np.mean([a, b])
        for a, b in zip([0.5] * 10 + [0.3] * 10 + [0.1] * 21, [0.5] * 10 + [0.4] * 10 + [0.3] * 10 + [0.2] * 11)
    )
    assert auc["cost"] == pytest.approx(want)
    assert not math.isnan(auc["performance"])


def test_cli_stop_and_batch_options(tmp_path):
    from inquire_opt.cli import main

    small = [
        "run",
        "--domain",
        "lds",
        "-N",
        "20",
        "-M",
        "8",
        "--queries",
        "4",
        "--runs",
        "1",
        "--tests",
        "1",
        "--agent",
        "corrections-only",
        "--quiet",
    ]
    assert main([*small, "--stop", "budget=40", "--out", str(tmp_path / "a")]) == 0
    config = json.loads((tmp_path / "a" / "config.json").read_text())
    assert config["asking"] == {"stop": ["budget=40"]}
    assert main([*small, "--stop", "gain=1", "--out", str(tmp_path / "b")]) == 2
    assert main([*small, "--batch", "0", "--out", str(tmp_path / "c")]) == 2
    assert main([*small, "--answer-prior", "0.5", "--out", str(tmp_path / "d")]) == 2  # no answer-model agent
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists() and not (tmp_path / "d").exists()


def test_an_auc_table_sums_every_agent_over_the_same_queries():
    rows = [
        {
            "agent": a,
            "task": 0,
            "run": 0,
            "query": q,
            "distance": 0.5 - 0.1 * q,
            "performance": 0.1 * q,
            "cumulative_cost": 10 * q,
        }
        for a, n in (("stopped", 2), ("full", 4))
        for q in range(n + 1)
    ]
    table = auc_table(rows)
    assert table["stopped"]["distance"] == pytest.approx(0.5 + 0.4 + 0.3 + 0.3 + 0.3)  # 0.3 carried to query 4
    assert table["full"]["distance"] == pytest.approx(0.5 + 0.4 + 0.3 + 0.2 + 0.1)
    assert table["stopped"]["performance"] == pytest.approx(0.0 + 0.1 + 0.2 + 0.2 + 0.2)
