import math

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.interactions import Binary, InteractionType, Preference
from inquire_opt.core.types import unit_rows
from inquire_opt.testing import check_interaction


def _r(values):
    """Reward matrix (N, 1) with R = values, via phi (N, 1), omega [[1]], beta 1."""
    return io.reward_matrix(np.asarray(values, dtype=float)[:, None], [[1.0]], 1.0)


def probs(kind, values):
    return np.exp(io.get_interaction(kind).log_probabilities(_r(values)))[..., 0]


def test_demonstration_probabilities_by_hand():
    p = probs("demonstration", [0.0, math.log(2), math.log(3)])
    np.testing.assert_allclose(p, [[1 / 6, 2 / 6, 3 / 6]], rtol=1e-12)


def test_preference_probabilities_by_hand():
    p = probs("preference", [0.0, math.log(3)])
    np.testing.assert_allclose(p, [[1 / 4, 3 / 4]], rtol=1e-12)


def test_correction_probabilities_by_hand_normalised_over_choices():
    # q = 0: raw ratios e(c)/(e(c)+e(q)) = 1/2 (c = q) and 3/4 -> normalised 2/5, 3/5
    p = probs("correction", [0.0, math.log(3)])
    np.testing.assert_allclose(p[0], [2 / 5, 3 / 5], rtol=1e-12)
    # q = 1: 1/4 and 1/2 -> 1/3, 2/3
    np.testing.assert_allclose(p[1], [1 / 3, 2 / 3], rtol=1e-12)


def test_binary_probabilities_by_hand():
    # e = [3, 1, 1]; q = 0: 3 / (3 + mean(1, 1)) = 3/4; q = 1: 1 / (1 + mean(3, 1)) = 1/3
    p = probs("binary", [math.log(3), 0.0, 0.0])
    np.testing.assert_allclose(p[0], [1 / 4, 3 / 4], rtol=1e-12)
    np.testing.assert_allclose(p[1], [2 / 3, 1 / 3], rtol=1e-12)


def test_binary_matches_paper_form_with_demo_probability():
    rng = np.random.default_rng(0)
    r = io.reward_matrix(rng.standard_normal((7, 3)), unit_rows(rng.standard_normal((4, 3))), 2.0)
    demo = np.exp(io.get_interaction("demonstration").log_probabilities(r))[0]  # (N, M)
    positive = demo / ((1 - demo) / (7 - 1) + demo)  # Eq. 63-65
    got = np.exp(io.get_interaction("binary").log_probabilities(r))[:, 1, :]
    np.testing.assert_allclose(got, positive, rtol=1e-12)


def test_binary_is_exact_when_one_trajectory_dominates():
    # e(q) >> the rest: log sum_{j != q} e(j) must not cancel to -inf
    r = _r([800.0, 0.0, -1.0])
    lp = io.get_interaction("binary").log_probabilities(r)
    assert np.all(np.isfinite(lp))
    # q = 0 negative: mean others = (1 + e^-1)/2, log P(-) = log(mean) - log(e^800 + mean)
    expected = math.log((1 + math.exp(-1)) / 2) - 800.0
    assert lp[0, 0, 0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("kind", ["demonstration", "preference", "correction", "binary"])
def test_choice_probabilities_sum_to_one(kind):
    # the public checker: every (q, w) sums to one within 1e-12, at beta 3 on unit features
    # and at beta 20 on features 5 * N(0, 1), as here before (N = 9, M = 6, d = 4)
    report = check_interaction(kind, n=9, m=6, d=4, seed=1, prob_tol=1e-12)
    assert "each (q, w) is a distribution over the choices at large rewards" in report


@pytest.mark.parametrize("n", [2, 3, 10, 57])
def test_preference_pair_decoding_covers_triu_order(n):
    i, j = np.triu_indices(n, 1)
    assert [Preference.pair(k, n) for k in range(len(i))] == list(zip(i.tolist(), j.tolist()))
    with pytest.raises(io.ConfigurationError):
        Preference.pair(len(i), n)


def _samples(n=5, d=3, seed=2):
    rng = np.random.default_rng(seed)
    return io.TrajectorySet(phi=unit_rows(rng.standard_normal((n, d))))


def test_implications_follow_table_1():
    t = _samples()
    demo_answer = io.Trajectory(phi=[1.0, 0.0, 0.0])
    f = io.Feedback(io.get_interaction("demonstration").make_query(0, t), demo_answer)
    np.testing.assert_array_equal(f.c_plus, [[1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(f.c_minus, t.phi)

    q = io.get_interaction("preference").make_query(3, t)  # pair (0, 4)
    assert q.index == (0, 4)
    f = io.Feedback(q, 1)
    np.testing.assert_array_equal(f.c_plus, t.phi[[4]])
    np.testing.assert_array_equal(f.c_minus, t.phi[[0]])

    q = io.get_interaction("correction").make_query(2, t)
    f = io.Feedback(q, demo_answer)
    np.testing.assert_array_equal(f.c_plus, [[1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(f.c_minus, t.phi[[2]])

    q = io.get_interaction("binary").make_query(1, t)
    fresh = _samples(seed=3)
    plus = io.Feedback(q, True, contrast=fresh)
    np.testing.assert_array_equal(plus.c_plus, t.phi[[1]])
    np.testing.assert_array_equal(plus.c_minus, fresh.phi)
    minus = io.Feedback(q, False, contrast=fresh)
    np.testing.assert_array_equal(minus.c_plus, fresh.phi)
    np.testing.assert_array_equal(minus.c_minus, t.phi[[1]])


def test_bad_answers_are_rejected():
    t = _samples()
    with pytest.raises(io.ConfigurationError, match="0 or 1"):
        io.Feedback(io.get_interaction("preference").make_query(0, t), 2)
    with pytest.raises(io.ConfigurationError, match="bool"):
        io.Feedback(io.get_interaction("binary").make_query(0, t), 1, contrast=t)
    with pytest.raises(io.ConfigurationError, match="contrast"):
        io.Feedback(io.get_interaction("binary").make_query(0, t), True)
    with pytest.raises(io.ConfigurationError, match="Trajectory"):
        io.Feedback(io.get_interaction("correction").make_query(0, t), 3)
    with pytest.raises(io.ShapeError, match="2 trajectories"):
        io.Query(io.get_interaction("preference"), None, t)


def test_a_fifth_type_plugs_in_through_the_registry():
    """A new type registered under a new name is usable by information_gain, agents and
    feedback without touching any other module."""

    class Triple(InteractionType):
        name = "triple-test"
        agent_name = "triple-test-only"
        query_order = "consecutive triples (q, q+1, q+2)"

        def num_queries(self, n):
            return n - 2

        def log_probabilities(self, r):
            idx = np.arange(r.shape[0] - 2)[:, None] + np.arange(3)
            x = r[idx]  # (Q, 3, M)
            return x - np.logaddexp.reduce(x, axis=1, keepdims=True)

        def make_query(self, index, samples):
            return io.Query(self, samples.state, samples.take([index, index + 1, index + 2]), samples=samples)

        def implication(self, feedback):
            phi = feedback.query.trajectories.phi
            k = feedback.answer
            return phi[[k]], np.delete(phi, k, axis=0)

    io.register_interaction(Triple())
    try:
        rng = np.random.default_rng(4)
        phi, omega = unit_rows(rng.standard_normal((6, 3))), unit_rows(rng.standard_normal((5, 3)))
        assert io.information_gain("triple-test", phi, omega, 2.0).shape == (4,)
        assert "triple-test-only" in io.agent_names()
        f = io.Feedback(Triple().make_query(1, io.TrajectorySet(phi=phi)), 2)
        np.testing.assert_array_equal(f.c_plus, phi[[3]])
    finally:
        io.INTERACTIONS._entries.pop("triple-test")


@pytest.mark.parametrize("answer", [True, False])
def test_binary_update_is_the_model_its_gain_assumes(answer):
    """update="mean" (the default): the likelihood that the update maximises is Eq. 8's
    P(+ | w) = e(q) / (e(q) + mean_T e(t)), the probability the gain computed, here
    with q's comparison set T the fresh contrast; "softmax" is Table 1's e(q) / (e(q) + sum_T e(t))."""
    t, fresh = _samples(), _samples(seed=3)
    rng = np.random.default_rng(4)
    w = rng.standard_normal((5, t.phi.shape[1]))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    beta = 7.0
    q = io.get_interaction("binary").make_query(1, t)
    got = io.FeedbackSet.from_feedback([io.Feedback(q, answer, contrast=fresh)], beta).log_likelihood(w)
    e_q = np.exp(beta * t.phi[1] @ w.T)
    e_t = np.exp(beta * fresh.phi @ w.T)
    p_plus = e_q / (e_q + e_t.mean(axis=0))
    np.testing.assert_allclose(got, np.log(p_plus if answer else 1 - p_plus), rtol=1e-9, atol=1e-14)
    # the selection's own probabilities for a query whose T is the contrast plus q
    joint = np.vstack([t.phi[[1]], fresh.phi])
    r = beta * joint @ w.T
    gain_p = np.exp(io.get_interaction("binary").log_probabilities(r))[0, 1]  # P(+) of q = row 0
    np.testing.assert_allclose(gain_p, e_q / (e_q + e_t.sum(axis=0) / (len(joint) - 1)), rtol=1e-12)

    softmax = Binary(update="softmax")
    q = softmax.make_query(1, t)
    got = io.FeedbackSet.from_feedback([io.Feedback(q, answer, contrast=fresh)], beta).log_likelihood(w)
    p_demo = e_q / (e_q + e_t.sum(axis=0))
    np.testing.assert_allclose(got, np.log(p_demo if answer else 1 - p_demo), rtol=1e-9, atol=1e-14)


def test_an_agent_chooses_its_binary_model():
    domain = io.make_domain("parameter-estimation", dim=3)
    default = io.InquireAgent(domain, ["binary"], sizes=io.SampleSizes(n_trajectories=20, n_weights=5))
    table = io.InquireAgent(
        domain,
        ["binary"],
        sizes=io.SampleSizes(n_trajectories=20, n_weights=5),
        type_options={"binary_update": "softmax"},
    )
    assert default.types[0].update == "mean" and table.types[0].update == "softmax"
    rng = np.random.default_rng(0)
    table.reset(rng)
    selection = table.select(None, rng)
    assert selection.query.kind is table.types[0]
    table.learn(selection.query, True, rng)
    assert table._packed.offsets is None  # Table 1's sets carry no weights
    default.reset(rng)
    selection = default.select(None, rng)
    default.learn(selection.query, True, rng)
    np.testing.assert_allclose(default._packed.offsets[1:], -np.log(19))  # the mean over T \\ q
    fresh = io.InquireAgent(
        domain,
        ["binary"],
        sizes=io.SampleSizes(n_trajectories=20, n_weights=5),
        type_options={"binary_contrast": "fresh"},
    )
    assert fresh.types[0].contrast == "fresh" and fresh.types[0].update == "mean"
    fresh.reset(rng)
    fresh.learn(fresh.select(None, rng).query, False, rng)
    np.testing.assert_allclose(fresh._packed.offsets[:20], -np.log(20))  # 20 fresh samples, c+ for a "no"
    with pytest.raises(io.ConfigurationError, match="binary update"):
        io.InquireAgent(
            domain,
            ["binary"],
            sizes=io.SampleSizes(n_trajectories=20, n_weights=5),
            type_options={"binary_update": "best"},
        )
    with pytest.raises(io.ConfigurationError, match="binary contrast"):
        io.InquireAgent(
            domain,
            ["binary"],
            sizes=io.SampleSizes(n_trajectories=20, n_weights=5),
            type_options={"binary_contrast": "all"},
        )


@pytest.mark.parametrize("answer", [True, False])
def test_by_default_a_binary_answer_is_judged_against_the_rest_of_its_sample_set(answer):
    """Table 1: c+ = q, c- = T \\ q (or the reverse), with T the set q was chosen from, so the
    update's likelihood is the probability the selection's gain used, to rounding."""
    t = _samples()
    rng = np.random.default_rng(4)
    w = rng.standard_normal((5, t.phi.shape[1]))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    beta = 7.0
    binary = io.get_interaction("binary")
    assert binary.contrast == "query"
    q = binary.make_query(2, t)
    fb = binary.make_feedback(q, answer, lambda: pytest.fail("the default draws no fresh samples"))
    rest = np.delete(t.phi, 2, axis=0)
    np.testing.assert_array_equal(fb.c_minus if answer else fb.c_plus, rest)
    got = io.FeedbackSet.from_feedback([fb], beta).log_likelihood(w)
    want = binary.log_probabilities(beta * t.phi @ w.T)[2, int(answer)]  # (query, choice 0 = "no", M)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-13)
    drawn = Binary(contrast="fresh").make_feedback(q, answer, lambda: _samples(seed=3))
    assert len(drawn.contrast) == len(_samples(seed=3))
    with pytest.raises(io.ConfigurationError, match="sample set"):
        binary.make_feedback(io.Query(binary, None, t.take([0])), answer, lambda: t)
