"""Acquisition functions (information gain, volume removal, random) and the DemPref agent."""

import math
import warnings

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.acquisition import gains  # noqa: E402
from inquire_opt.acquisition.base import (
    ACQUISITIONS,
    VolumeRemoval,
    get_acquisition,
    volume_removal_from_log_probabilities,
)
from inquire_opt.acquisition.information_gain import GainWorkspace, reward_matrix
from inquire_opt.core.types import unit_rows
from inquire_opt.learning.agents import DemPrefAgent, applicable_agents

TYPES = ("demonstration", "preference", "correction", "binary")
N, M = 7, 5


def _problem(seed=0, n=N, m=M, d=3, beta=3.0, scale=1.0):
    rng = np.random.default_rng(seed)
    phi = scale * rng.standard_normal((n, d))
    omega = unit_rows(rng.standard_normal((m, d)))
    return reward_matrix(phi, omega, beta)


def _dense_volume_removal(interaction, r):
    """The definition, written out: 1 - sum_c Pbar(c|q)^2, Pbar = mean over w of P(c|q,w)."""
    p = np.exp(interaction.log_probabilities(r))  # (Q, C, M)
    pbar = p.mean(axis=2)
    return 1.0 - (pbar**2).sum(axis=1)


def _tiny_workspace(n=N, m=M):
    """Two query rows per block: smaller than the problem, so the loops run several blocks."""
    ws = GainWorkspace(block_bytes=8 * n * m * 2)
    assert ws.rows_per_block(n * m) == 2
    return ws


@pytest.mark.parametrize("kind", TYPES)
@pytest.mark.parametrize("kernel", ["auto", "factored", "stable"])
@pytest.mark.parametrize("blocked", [False, True])
def test_volume_removal_matches_dense_definition(kind, kernel, blocked):
    interaction = io.get_interaction(kind)
    r = _problem(seed=1)
    ws = _tiny_workspace() if blocked else None
    got = VolumeRemoval(kernel)(interaction, r, workspace=ws)
    want = _dense_volume_removal(interaction, r)
    assert got.shape == (interaction.num_queries(N),)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)
    np.testing.assert_allclose(VolumeRemoval().dense(interaction, r), want, rtol=1e-9, atol=0)
    assert np.all(got > 0) and np.all(got < 1)


def test_preference_volume_removal_is_two_pbar_products_in_triu_order():
    r = _problem(seed=2)
    got = ACQUISITIONS.get("volume-removal")(io.get_interaction("preference"), r)
    i, j = np.triu_indices(N, 1)
    p_i = (1.0 / (1.0 + np.exp(r[j] - r[i]))).mean(axis=1)
    np.testing.assert_allclose(got, 2 * p_i * (1 - p_i), rtol=1e-12)


def test_volume_removal_keeps_precision_when_the_answer_is_nearly_certain():
    """Two trajectories far apart: Pbar(j) ~ e^-40; the score must be ~2 e^-40, not 0."""
    r = np.array([[0.0, 0.0], [-40.0, -41.0]])
    got = VolumeRemoval()(io.get_interaction("preference"), r)
    want = 2 * np.mean(1 / (1 + np.exp([40.0, 41.0])))
    np.testing.assert_allclose(got, [want], rtol=1e-12)
    dense = volume_removal_from_log_probabilities(io.get_interaction("preference").log_probabilities(r))
    np.testing.assert_allclose(dense, [want], rtol=1e-12)


@pytest.mark.parametrize("kind", TYPES)
@pytest.mark.parametrize("kernel", ["auto", "stable"])
def test_volume_removal_no_warnings_at_high_beta_with_large_features(kind, kernel):
    interaction = io.get_interaction(kind)
    r = _problem(seed=3, n=12, m=6, beta=200.0, scale=50.0)
    assert np.ptp(r, axis=0).max() > 1e4  # far beyond the factored range
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            got = VolumeRemoval(kernel)(interaction, r, workspace=_tiny_workspace(12, 6))
    n_choices = 2 if kind in ("preference", "binary") else 12
    assert np.all(np.isfinite(got)) and np.all(got >= 0) and np.all(got <= 1 - 1 / n_choices + 1e-12)
    np.testing.assert_allclose(got, _dense_volume_removal(interaction, r), rtol=0, atol=1e-12)


def test_information_gain_acquisition_is_the_types_own_gain():
    r = _problem(seed=4)
    ig = get_acquisition("information-gain")
    for kind in TYPES:
        t = io.get_interaction(kind)
        np.testing.assert_array_equal(ig(t, r, workspace=GainWorkspace()), gains(t, r, GainWorkspace()))
        np.testing.assert_allclose(ig.dense(t, r), gains(t, r), rtol=1e-9)


def test_random_acquisition_reproducible_and_covers_queries():
    rand = get_acquisition("random")
    pref = io.get_interaction("preference")
    r = _problem(seed=5)
    a = rand(pref, r, rng=np.random.default_rng(11))
    b = rand(pref, r, rng=np.random.default_rng(11))
    np.testing.assert_array_equal(a, b)
    assert a.shape == (pref.num_queries(N),)
    rng = np.random.default_rng(12)
    picks = {int(np.argmax(rand(pref, r, rng=rng))) for _ in range(200)}
    assert len(picks) >= 15  # 21 pairs: a uniform argmax visits most of them
    with pytest.raises(io.ConfigurationError, match="rng"):
        rand(pref, r)


def test_unknown_acquisition_names_close_matches():
    with pytest.raises(io.UnknownNameError, match="Did you mean 'volume-removal'"):
        get_acquisition("volume-removel")
    domain = io.make_domain("parameter-estimation")
    with pytest.raises(io.UnknownNameError, match="Did you mean 'information-gain'"):
        io.InquireAgent(domain, ["preference"], selection=io.SelectionOptions(acquisition="information_gain"))
    with pytest.raises(io.UnknownNameError, match="Did you mean 'random'"):
        io.make_agent("preferences-only", domain, acquisition="randm")
    with pytest.raises(io.ConfigurationError, match="kernel"):
        VolumeRemoval("fast")


def test_agent_with_volume_removal_picks_its_argmax():
    domain = io.make_domain("parameter-estimation")
    agent = io.make_agent(
        "inquire", domain, sizes=io.SampleSizes(n_trajectories=20, n_weights=8), acquisition="volume-removal"
    )
    rng = np.random.default_rng(7)
    agent.reset(rng)
    state_rng = np.random.default_rng(8)
    sel = agent.select(None, state_rng)
    # replay the same samples
    samples = domain.sample_trajectories(None, 20, np.random.default_rng(8))
    r = reward_matrix(samples.phi, agent.belief.omega, agent.beta)
    vr = {t: VolumeRemoval()(io.get_interaction(t), r) for t in agent.interactions}
    best_type = max(vr, key=lambda t: vr[t].max())
    assert sel.acquisition == "volume-removal"
    assert sel.query.interaction == best_type
    assert sel.value == pytest.approx(vr[best_type].max(), rel=1e-12)
    want = io.get_interaction(best_type).make_query(int(np.argmax(vr[best_type])), samples)
    assert sel.query.index == want.index
    assert sel.values == pytest.approx({t: v.max() for t, v in vr.items()}, rel=1e-12)
    # the default stays information gain, and Selection.value is the gain
    ig_agent = io.make_agent("inquire", domain, sizes=io.SampleSizes(n_trajectories=20, n_weights=8))
    ig_agent.reset(np.random.default_rng(7))
    ig = ig_agent.select(None, np.random.default_rng(8))
    best_ig = max(gains(io.get_interaction(t), r).max() for t in ig_agent.interactions)
    assert ig.acquisition == "information-gain" and ig.value == pytest.approx(best_ig, rel=1e-12)


def test_select_queries_over_given_samples():
    domain = io.make_domain("parameter-estimation")
    agent = io.make_agent(
        "preferences-only", domain, sizes=io.SampleSizes(n_trajectories=20, n_weights=8), acquisition="volume-removal"
    )
    agent.reset(np.random.default_rng(13))
    samples = domain.sample_trajectories(None, 20, np.random.default_rng(14))
    sel = agent.select(None, np.random.default_rng(15), samples=samples)
    assert sel.query.samples is samples
    vr = VolumeRemoval()(io.get_interaction("preference"), reward_matrix(samples.phi, agent.belief.omega, agent.beta))
    assert sel.query.index == io.get_interaction("preference").pair(int(np.argmax(vr)), 20)
    with pytest.raises(io.ConfigurationError, match="TrajectorySet"):
        agent.select(None, np.random.default_rng(15), samples=samples.phi)


def test_volume_removal_type_choice_weighs_by_cost():
    domain = io.make_domain("parameter-estimation")
    costs = io.PAPER_COSTS
    agent = io.make_agent(
        "inquire-weighted",
        domain,
        costs=costs,
        sizes=io.SampleSizes(n_trajectories=20, n_weights=8),
        acquisition="volume-removal",
    )
    agent.reset(np.random.default_rng(9))
    sel = agent.select(None, np.random.default_rng(10))
    scores = {t: g / math.log(costs[t]) for t, g in sel.values.items()}
    assert sel.query.interaction == max(scores, key=scores.get)
    assert sel.score == pytest.approx(max(scores.values()))


# ------------------------------------------------------------------- DemPref


@pytest.fixture(scope="module")
def lds():
    return io.make_domain("lds")


def _drive(agent, domain, k, seed=0):
    rng = np.random.default_rng(seed)
    w_star = domain.random_weights(rng)
    teacher = io.OracleTeacher(domain, w_star, n_trajectories=30)
    agent.reset(rng)
    asked = []
    for _ in range(k):
        sel = agent.select(domain.random_state(rng), rng)
        asked.append(sel.query.interaction)
        assert sel.acquisition == "volume-removal"
        agent.learn(sel.query, teacher.answer(sel.query, rng), rng)
    return asked


def test_dempref_asks_n_demonstrations_then_preferences(lds):
    agent = io.make_agent("dempref", lds, n_demonstrations=2, sizes=io.SampleSizes(n_trajectories=30, n_weights=10))
    assert isinstance(agent, DemPrefAgent) and agent.n_demonstrations == 2
    assert agent.acquisition.name == "volume-removal"
    asked = _drive(agent, lds, 5)
    assert asked == ["demonstration"] * 2 + ["preference"] * 3
    assert len(agent.feedback) == 5  # demonstrations are kept in the belief's feedback
    assert [f.query.interaction for f in agent.feedback[:2]] == ["demonstration"] * 2
    # reset restarts the count
    assert _drive(agent, lds, 3, seed=1) == ["demonstration", "demonstration", "preference"]


def test_dempref_default_three_demonstrations_and_fixed_acquisition(lds):
    agent = io.make_agent(
        "dempref", lds, acquisition="information-gain", sizes=io.SampleSizes(n_trajectories=30, n_weights=10)
    )
    assert agent.n_demonstrations == 3
    assert agent.acquisition.name == "volume-removal"  # the spec's own acquisition wins
    assert agent.interactions == ("demonstration", "preference")


def test_dempref_zero_demonstrations_asks_only_preferences(lds):
    agent = io.make_agent("dempref", lds, n_demonstrations=0, sizes=io.SampleSizes(n_trajectories=30, n_weights=10))
    assert _drive(agent, lds, 3) == ["preference"] * 3


def test_dempref_refuses_a_domain_without_demonstrations():
    domain = io.make_domain("parameter-estimation")
    with pytest.raises(io.ConfigurationError, match=r"does not offer \['demonstration'\]"):
        io.make_agent("dempref", domain)
    with pytest.raises(io.ConfigurationError, match="n_demonstrations"):
        DemPrefAgent(io.make_domain("lds"), n_demonstrations=-1)


def test_dempref_is_named_but_not_a_default_agent(lds):
    assert "dempref" in io.agent_names()
    assert "dempref" not in applicable_agents(lds)
    assert applicable_agents(lds) == ["inquire", "demo-only", "preferences-only", "corrections-only", "binary-only"]
