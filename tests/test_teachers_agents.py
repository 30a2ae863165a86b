import math

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.types import unit_rows


@pytest.fixture
def domain():
    return io.make_domain("parameter-estimation")


def _teacher(domain, seed=0, n=200):
    w_star = domain.random_weights(np.random.default_rng(seed))
    return io.OracleTeacher(domain, w_star, n_trajectories=n), w_star


def test_oracle_preference_picks_higher_reward(domain):
    teacher, w = _teacher(domain)
    rng = np.random.default_rng(1)
    pref = io.get_interaction("preference")
    for k in range(20):
        samples = domain.sample_trajectories(None, 10, rng)
        q = pref.make_query(k, samples)
        answer = teacher.answer(q, rng)
        r = q.trajectories.phi @ w
        assert r[answer] == r.max()


def test_oracle_binary_uses_alpha_quantile(domain):
    teacher, w = _teacher(domain)
    rng = np.random.default_rng(2)
    binary = io.get_interaction("binary")
    best = io.TrajectorySet(phi=w[None])  # reward 1: above every sample
    worst = io.TrajectorySet(phi=-w[None])
    assert teacher.answer(binary.make_query(0, best), rng) is True
    assert teacher.answer(binary.make_query(0, worst), rng) is False
    # a reward at the median of the distribution is below the 0.75 quantile
    samples = domain.sample_trajectories(None, 2000, rng)
    r = samples.phi @ w
    median = samples.take([int(np.argsort(r)[1000])])
    assert teacher.answer(binary.make_query(0, median), rng) is False


def test_oracle_correction_improves_on_query_and_weighs_distance(domain):
    teacher, w = _teacher(domain)
    rng = np.random.default_rng(3)
    corr = io.get_interaction("correction")
    for _ in range(10):
        samples = domain.sample_trajectories(None, 50, rng)
        q = corr.make_query(int(np.argmin(samples.phi @ w)), samples)
        answer = teacher.answer(q, rng)
        assert answer.reward(w) > q.trajectories[0].reward(w)


def test_oracle_correction_falls_back_visibly_near_the_optimum(domain):
    teacher, w = _teacher(domain)
    teacher.max_rejection_rounds = 1
    corr = io.get_interaction("correction")
    near = io.TrajectorySet(phi=unit_rows((w + 1e-4 * np.ones_like(w))[None]))
    answer = teacher.answer(corr.make_query(0, near), np.random.default_rng(4))
    assert answer.reward(w) >= near.phi[0] @ w
    assert teacher.stats["correction_fallbacks"] == 1


def test_teacher_rejects_bad_input(domain):
    with pytest.raises(io.ShapeError):
        io.OracleTeacher(domain, np.ones(3))
    with pytest.raises(io.ConfigurationError, match="alpha"):
        io.OracleTeacher(domain, np.ones(8), alpha=1.5)
    with pytest.raises(io.ConfigurationError, match="N"):
        io.OracleTeacher(domain, np.ones(8), n_trajectories=1)


def test_type_choice_follows_eq_10_with_and_without_costs(domain, monkeypatch):
    """Best gains: preference 0.5, binary 0.4.  Unweighted, the preference wins; with the
    paper's costs, 0.4 / log 5 = 0.249 beats 0.5 / log 10 = 0.217 and binary wins."""
    rng = np.random.default_rng(5)
    pref, binary = io.get_interaction("preference"), io.get_interaction("binary")
    monkeypatch.setattr(pref, "gain_kernel", lambda t, r, ws=None: np.array([0.1, 0.5, 0.2]))
    monkeypatch.setattr(binary, "gain_kernel", lambda t, r, ws=None: np.array([0.4, 0.0, 0.1]))
    plain = io.InquireAgent(domain, ["preference", "binary"], sizes=io.SampleSizes(n_trajectories=3, n_weights=4))
    plain.reset(rng)
    sel = plain.select(None, rng)
    assert sel.query.interaction == "preference" and sel.value == 0.5 and sel.query.index == (0, 2)
    weighted = io.InquireAgent(
        domain, ["preference", "binary"], costs=io.PAPER_COSTS, sizes=io.SampleSizes(n_trajectories=3, n_weights=4)
    )
    weighted.reset(rng)
    sel = weighted.select(None, rng)
    assert sel.query.interaction == "binary" and sel.score == pytest.approx(0.4 / math.log(5))
    assert sel.values == {"preference": 0.5, "binary": 0.4}


def test_agent_construction_errors(domain):
    with pytest.raises(io.ConfigurationError, match="does not offer"):
        io.InquireAgent(domain, ["demonstration"])
    with pytest.raises(io.ConfigurationError, match="> 1"):
        io.InquireAgent(domain, ["binary"], costs={"binary": 1.0})
    with pytest.raises(io.ConfigurationError, match="> 1"):
        io.InquireAgent(domain, ["binary"], costs={"binary": 0.5})
    # a type without a given cost costs its own default_cost (the paper's, for the paper's types)
    assert io.InquireAgent(domain, ["binary", "preference"], costs={"binary": 6.0}).costs == {
        "binary": 6.0,
        "preference": 10.0,
    }
    with pytest.raises(io.ConfigurationError, match="unknown agent option 'binary_updat'; did you mean"):
        io.InquireAgent(domain, ["binary"], binary_updat="mean")  # a misspelt keyword
    with pytest.raises(io.ConfigurationError, match="unknown interaction-type option 'binary_updat'; did you mean"):
        io.InquireAgent(domain, ["binary"], type_options={"binary_updat": "mean"})
    with pytest.raises(io.ConfigurationError, match="sizes must be a SampleSizes, got dict"):
        io.InquireAgent(domain, ["binary"], sizes={"n_trajectories": 5})
    with pytest.raises(io.ConfigurationError, match="M"):
        io.InquireAgent(domain, ["binary"], sizes=io.SampleSizes(n_weights=0))
    with pytest.raises(io.ConfigurationError, match="N"):
        io.InquireAgent(domain, ["binary"], sizes=io.SampleSizes(n_trajectories=1))
    with pytest.raises(io.UnknownNameError, match="Did you mean 'corrections-only'"):
        io.make_agent("correction-only", domain)


def test_agent_learns_toward_truth_from_oracle(domain):
    rng = np.random.default_rng(6)
    teacher, w = _teacher(domain, seed=7, n=100)
    agent = io.make_agent("inquire", domain, sizes=io.SampleSizes(n_trajectories=100, n_weights=30))
    belief = agent.reset(rng)
    start = math.acos(np.clip(belief.w_hat @ w, -1, 1))
    for _ in range(8):
        sel = agent.select(None, rng)
        belief = agent.learn(sel.query, teacher.answer(sel.query, rng), rng)
    assert math.acos(np.clip(belief.w_hat @ w, -1, 1)) < min(start, 0.6)
    assert len(agent.feedback) == 8
