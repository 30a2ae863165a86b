"""Weight solver and belief sampler tests (gradient ascent and the paper's restarts)."""

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.types import unit_rows


def _angle_deg(a, b):
    a, b = np.asarray(a) / np.linalg.norm(a), np.asarray(b) / np.linalg.norm(b)
    return np.degrees(np.arccos(np.clip(a @ b, -1, 1)))


def _tangent(w, g):
    return g - (g @ w) * w


def _pairwise_problem(rng, d=5, k=4):
    """Preferences whose rejected option differs from the accepted one along one
    direction u only: l(w) = -sum_k softplus(-s_k beta u.w) with s_k > 0 is
    maximised on the sphere exactly at w = u."""
    u = unit_rows(rng.standard_normal((1, d)))[0]
    sets = []
    for _ in range(k):
        base = rng.standard_normal(d)
        sets.append((base[None, :], (base - rng.uniform(0.2, 1.0) * u)[None, :]))
    return u, sets


@pytest.mark.parametrize("step_rule", ["fixed", "backtrack", "adaptive"])
def test_gradient_ascent_reaches_known_optimum(step_rule):
    rng = np.random.default_rng(0)
    u, sets = _pairwise_problem(rng)
    fs = io.FeedbackSet.from_sets(sets, beta=5.0)
    solver = io.make_solver("gradient-ascent", step_rule=step_rule, step=5e-3, tol=1e-9, max_iter=200_000)
    result = solver.fit(fs, unit_rows(rng.standard_normal((6, 5))))
    assert result.status is io.SolverStatus.OPTIMAL, result.message
    for w in result.w:
        assert _angle_deg(w, u) < 0.05
        assert np.linalg.norm(w) == pytest.approx(1.0)
        # first-order optimality on the sphere: the gradient is parallel to w
        _, g = fs.log_likelihood_and_gradient(w[None])
        assert np.linalg.norm(_tangent(w, g[0])) < 1e-5 * max(1.0, np.linalg.norm(g[0]))


def test_fixed_and_adaptive_steps_agree_on_paper_like_feedback():
    rng = np.random.default_rng(1)
    w_star = unit_rows(rng.standard_normal((1, 8)))[0]
    sets = []
    for _ in range(10):
        a, b = unit_rows(rng.standard_normal((2, 8)))
        sets.append((a[None], b[None]) if a @ w_star > b @ w_star else (b[None], a[None]))
    fs = io.FeedbackSet.from_sets(sets, beta=20.0)
    start = unit_rows(rng.standard_normal((1, 8)))
    # separable, noise-free preferences: a nearly flat likelihood, where the paper's fixed
    # step needs ~10^4 iterations (the original implementation's bottleneck)
    fixed = io.make_solver("gradient-ascent", step_rule="fixed", step=5e-4, tol=1e-5).fit(fs, start)
    fast = io.make_solver("gradient-ascent", step_rule="adaptive", step=5e-4, tol=1e-5).fit(fs, start)
    best = io.make_solver("gradient-ascent", step_rule="adaptive", tol=1e-10).fit(fs, start)
    assert fixed.status.ok and fast.status.ok and best.status.ok
    # so flat that both stop within 5e-3 nats of the optimum yet ~20 degrees from it; they
    # follow nearly the same path, so they stop close to each other
    assert best.log_likelihood[0] - fixed.log_likelihood[0] < 5e-3
    assert best.log_likelihood[0] - fast.log_likelihood[0] < 5e-3
    assert _angle_deg(fixed.w[0], fast.w[0]) < 5
    assert fast.iterations[0] * 100 < fixed.iterations[0]


def test_max_iterations_is_reported_not_hidden():
    rng = np.random.default_rng(2)
    _, sets = _pairwise_problem(rng)
    fs = io.FeedbackSet.from_sets(sets, beta=5.0)
    result = io.make_solver("gradient-ascent", step_rule="fixed", max_iter=3, tol=1e-12).fit(
        fs, unit_rows(rng.standard_normal((4, 5)))
    )
    assert result.status is io.SolverStatus.MAX_ITERATIONS
    assert "did not reach" in result.message
    assert not result.status.ok


def test_unknown_and_bad_solver_options_are_errors():
    with pytest.raises(io.ConfigurationError, match="unknown option.*stepsize"):
        io.make_solver("gradient-ascent", stepsize=0.1)
    with pytest.raises(io.ConfigurationError, match="step must be a positive number"):
        io.make_solver("gradient-ascent", step=-1.0)
    with pytest.raises(io.UnknownNameError, match="gradient-ascent"):
        io.make_solver("gradient-ascnt")


def _preference_feedback(rng, w_star, k=20, d=8):
    sets = []
    for _ in range(k):
        a, b = unit_rows(rng.standard_normal((2, d)))
        sets.append((a[None], b[None]) if a @ w_star > b @ w_star else (b[None], a[None]))
    return io.FeedbackSet.from_sets(sets, beta=20.0)


def test_restart_belief_keeps_spread_and_converged_restarts_collapse():
    """The belief-collapse trap: M restarts stopped at the loose threshold stay spread,
    M restarts converged to the tight threshold land on (nearly) one point, and with
    them the information gain of every query vanishes."""
    rng = np.random.default_rng(3)
    w_star = unit_rows(rng.standard_normal((1, 8)))[0]
    fs = _preference_feedback(rng, w_star)
    prior = io.Belief.uniform(8, 100, rng)
    spread_belief = io.make_belief_sampler("restarts").update(fs, prior, rng)
    collapsed = io.make_belief_sampler("restarts", sample_tol=1e-7).update(fs, prior, rng)
    assert spread_belief.spread > 0.05
    assert collapsed.spread < 0.2 * spread_belief.spread
    phi = unit_rows(rng.standard_normal((300, 8)))
    g_spread = io.information_gain("preference", phi, spread_belief.omega, 20.0).max()
    g_collapsed = io.information_gain("preference", phi, collapsed.omega, 20.0).max()
    assert g_collapsed < 0.5 * g_spread
    # w_hat is the converged estimate: tangent gradient (almost) zero
    _, g = fs.log_likelihood_and_gradient(spread_belief.w_hat[None])
    assert 5e-4 * np.linalg.norm(_tangent(spread_belief.w_hat, g[0])) < 1e-6
    assert _angle_deg(spread_belief.w_hat, w_star) < 45


def test_restart_belief_without_feedback_is_uniform():
    rng = np.random.default_rng(4)
    prior = io.Belief.uniform(6, 50, rng)
    b = io.make_belief_sampler("restarts").update(io.FeedbackSet.from_sets([], 20.0), prior, rng)
    assert b.omega.shape == (50, 6)
    np.testing.assert_allclose(np.linalg.norm(b.omega, axis=1), 1.0)


def test_backtracking_samples_stop_where_a_fixed_step_oscillates():
    """Binary-only learning at beta = 20 with the original's fixed step 0.005 and Table 1's
    binary sets (``binary_update="softmax"``, whose positive answers pull hardest): at
    some update almost every sample oscillates until the iteration limit.  On that same
    feedback, backtracking (never a longer step) stops."""
    import warnings

    from inquire_opt.learning.weight_solvers import SolverWarning

    rng = np.random.default_rng(4)
    domain = io.make_domain("parameter-estimation")
    teacher = io.OracleTeacher(domain, domain.random_weights(rng), n_trajectories=300)
    sampler = io.make_belief_sampler("restarts", sample_step_rule="fixed", max_iter=1000)
    agent = io.make_agent(
        "binary-only",
        domain,
        sizes=io.SampleSizes(n_trajectories=300, n_weights=100),
        belief_sampler=sampler,
        type_options={"binary_update": "softmax"},
    )
    agent.reset(rng)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SolverWarning)
        for _ in range(20):
            selection = agent.select(None, rng)
            agent.learn(selection.query, teacher.answer(selection.query, rng), rng)
            if caught:
                break
    assert caught and "max_iterations" in str(caught[0].message)
    fs = io.FeedbackSet.from_feedback(agent.feedback, 20.0)
    starts = unit_rows(rng.standard_normal((100, 8)))
    fixed = io.make_solver("gradient-ascent", step=5e-3, tol=1e-2, step_rule="fixed", max_iter=1000).fit(fs, starts)
    back = io.make_solver("gradient-ascent", step=5e-3, tol=1e-2, step_rule="backtrack", max_iter=1000).fit(fs, starts)
    assert fixed.status is io.SolverStatus.MAX_ITERATIONS
    assert back.status is io.SolverStatus.OPTIMAL, back.message
    assert back.iterations.max() < 200
