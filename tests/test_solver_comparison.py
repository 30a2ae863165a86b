"""Gradient ascent against IPOPT and Clarabel on the same feedback.

Consistent feedback: the oracle's answers to random preference and correction
queries on parameter estimation (beta = 20): all three must agree within
0.5 degrees, and Clarabel's ball optimum lies on the sphere (certified).

Conflicting feedback: the same queries, with every preference also answered
the other way (two teachers who disagree), so that the likelihood peaks
inside the ball: gradient ascent and
IPOPT (both exact on the sphere, from the same starts) agree with each other
and reach the same likelihood; Clarabel returns the normalised ball optimum,
flags it as not certified (status optimal_inaccurate, ``on_sphere`` False) and
its likelihood on the sphere is no higher than theirs.
"""

import math

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.types import unit_rows
from inquire_opt.learning.weight_solvers import SOLVERS, SolverWarning, check_result

pytestmark = pytest.mark.skipif(
    not (SOLVERS.get("ipopt").available() and SOLVERS.get("clarabel").available()),
    reason="needs casadi, cvxpy and clarabel",
)


def angle_deg(a, b):
    return math.degrees(math.acos(float(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def oracle_feedback(seed, k=20, conflict=False, beta=20.0):
    rng = np.random.default_rng(seed)
    domain = io.make_domain("parameter-estimation")
    w_star = domain.random_weights(rng)
    teacher = io.OracleTeacher(domain, w_star, n_trajectories=200)
    feedback = []
    for i in range(k):
        samples = domain.sample_trajectories(None, 50, rng)
        kind = io.get_interaction("preference" if i % 2 == 0 else "correction")
        query = kind.make_query(int(rng.integers(kind.num_queries(50))), samples)
        answer = teacher.answer(query, rng)
        feedback.append(io.Feedback(query, answer))
        if conflict and kind.name == "preference":
            feedback.append(io.Feedback(query, 1 - answer))
    return w_star, io.FeedbackSet.from_feedback(feedback, beta), rng


def fits(fs, rng):
    starts = unit_rows(rng.standard_normal((4, fs.dim)))
    return {
        "gradient-ascent": io.make_solver("gradient-ascent", tol=1e-10).fit(fs, starts),
        "ipopt": io.make_solver("ipopt").fit(fs, starts),
        "clarabel": io.make_solver("clarabel").fit(fs, starts),
    }


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_consistent_feedback_all_solvers_agree_within_half_a_degree(seed):
    w_star, fs, rng = oracle_feedback(seed)
    result = fits(fs, rng)
    assert result["ipopt"].status is io.SolverStatus.OPTIMAL
    assert result["clarabel"].status is io.SolverStatus.OPTIMAL
    assert bool(np.all(result["clarabel"].extra["certified"]))
    assert result["gradient-ascent"].status.ok
    ga, ip, cl = (result[k].best for k in ("gradient-ascent", "ipopt", "clarabel"))
    assert angle_deg(ga, ip) < 0.5
    assert angle_deg(ga, cl) < 0.5
    assert angle_deg(ip, cl) < 0.5
    assert angle_deg(ip, w_star) < 60  # and the estimate is informative


@pytest.mark.parametrize("seed", [3, 4])
def test_conflicting_feedback_what_each_solver_returns(seed):
    _, fs, rng = oracle_feedback(seed, conflict=True)
    result = fits(fs, rng)
    ga, ip, cl = result["gradient-ascent"], result["ipopt"], result["clarabel"]
    assert ip.status is io.SolverStatus.OPTIMAL and ga.status.ok
    # exact solvers: same optimum, same likelihood
    assert angle_deg(ga.best, ip.best) < 0.5
    assert ga.log_likelihood.max() == pytest.approx(ip.log_likelihood.max(), abs=1e-8)
    # the relaxation: inside the ball, not certified, and no better on the sphere
    assert cl.status is io.SolverStatus.OPTIMAL_INACCURATE
    assert not np.any(cl.extra["on_sphere"]) and np.all(cl.extra["norm"] < 1 - 1e-3)
    assert "not certified" in cl.message
    assert cl.log_likelihood.max() <= ip.log_likelihood.max() + 1e-9
    with pytest.warns(SolverWarning, match="not certified"):
        check_result(cl)


def test_clarabel_can_refuse_set_valued_feedback():
    rng = np.random.default_rng(5)
    q = unit_rows(rng.standard_normal((1, 4)))
    t = unit_rows(rng.standard_normal((30, 4)))
    fs = io.FeedbackSet.from_sets([(t, q)], 20.0, ("binary",))
    with pytest.raises(io.SolverError, match="binary"):
        io.make_solver("clarabel", set_valued="refuse").fit(fs, q)
