"""Contract tests that every registered weight solver must pass.

Problems with known optima: a one-direction problem whose optimum is known in
closed form, a symmetric conflict whose optimal value is known, and random
conflicting problems on the circle (d = 2) whose optimum is found by an
exhaustive angle grid.  A solver whose package is missing skips itself.
"""

import math
import warnings

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.types import unit_rows
from inquire_opt.learning.weight_solvers import SOLVERS, SolverWarning, WeightSolver, check_result
from inquire_opt.testing import check_solver

TIGHT = {"gradient-ascent": {"tol": 1e-10}, "ipopt": {}, "clarabel": {}}


def solver_params():
    out = []
    for name in SOLVERS:
        cls = SOLVERS.get(name)
        mark = pytest.mark.skipif(not cls.available(), reason=f"{name} needs {cls.missing_modules()}")
        out.append(pytest.param(name, marks=mark, id=name))
    return out


def make(name):
    return io.make_solver(name, **TIGHT.get(name, {}))


def disclaims_optimum(result):
    """A relaxation (Clarabel on the ball) that says its point is not the certified
    sphere optimum: then it owes a non-OPTIMAL status and a message, not the optimum."""
    certified = result.extra.get("certified")
    if certified is None or np.all(certified):
        return False
    assert result.status is not io.SolverStatus.OPTIMAL
    assert "not certified" in result.message
    return True


def angle_deg(a, b):
    a, b = np.asarray(a) / np.linalg.norm(a), np.asarray(b) / np.linalg.norm(b)
    return math.degrees(math.acos(float(np.clip(a @ b, -1, 1))))


def tangent_norm(fs, w):
    _, g = fs.log_likelihood_and_gradient(w[None])
    g = g[0]
    return np.linalg.norm(g - (g @ w) * w), np.linalg.norm(g)


def direction_problem(rng, d=6, k=5, beta=5.0):
    """Accepted and rejected options differ along u only: the sphere optimum is u."""
    u = unit_rows(rng.standard_normal((1, d)))[0]
    sets = []
    for _ in range(k):
        base = rng.standard_normal(d)
        sets.append((base[None], (base - rng.uniform(0.2, 1.0) * u)[None]))
    return u, io.FeedbackSet.from_sets(sets, beta)


def circle_problem(rng, k=6, beta=3.0, set_valued=False):
    sets = []
    for i in range(k):
        if set_valued and i % 2 == 0:
            sets.append((rng.standard_normal((4, 2)), rng.standard_normal((1, 2))))
        else:
            sets.append((rng.standard_normal((1, 2)), rng.standard_normal((1 + i % 3, 2))))
    return io.FeedbackSet.from_sets(sets, beta)


def grid_optimum(fs, n=200_000):
    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    w = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    ll = fs.log_likelihood(w)
    k = int(np.argmax(ll))
    return w[k], float(ll[k])


@pytest.mark.parametrize("name", solver_params())
def test_known_direction_optimum_and_first_order_optimality(name):
    rng = np.random.default_rng(0)
    u, fs = direction_problem(rng)
    result = make(name).fit(fs, unit_rows(rng.standard_normal((3, 6))))
    assert result.status.ok, result.message
    assert result.w.shape == (3, 6) and result.log_likelihood.shape == (3,) and result.time >= 0
    assert result.solver == name and isinstance(result.status, io.SolverStatus)
    for w in result.w:
        assert angle_deg(w, u) < 0.05
        assert np.linalg.norm(w) == pytest.approx(1.0, abs=1e-12)
        tangent, full = tangent_norm(fs, w)
        assert tangent < 1e-4 * max(1.0, full)  # gradient parallel to w


@pytest.mark.parametrize("name", solver_params())
def test_symmetric_conflict_reaches_known_optimal_value(name):
    """a > b and b > a: l(w) = -softplus(beta u.w) - softplus(-beta u.w) <= -2 log 2,
    with equality on the great circle u.w = 0."""
    rng = np.random.default_rng(1)
    a, b = rng.standard_normal((2, 4))
    fs = io.FeedbackSet.from_sets([(a[None], b[None]), (b[None], a[None])], beta=4.0)
    result = make(name).fit(fs, unit_rows(rng.standard_normal((3, 4))))
    u = (a - b) / np.linalg.norm(a - b)
    assert result.status.ok, result.message
    if disclaims_optimum(result):
        return
    np.testing.assert_allclose(result.log_likelihood, -2 * math.log(2), atol=1e-7)
    np.testing.assert_allclose(result.w @ u, 0.0, atol=1e-3)


@pytest.mark.parametrize("name", solver_params())
@pytest.mark.parametrize("seed", [2, 3, 4])
def test_conflicting_problem_matches_exhaustive_circle_search(name, seed):
    rng = np.random.default_rng(seed)
    fs = circle_problem(rng)
    w_grid, ll_grid = grid_optimum(fs)
    result = make(name).fit(fs, unit_rows(rng.standard_normal((8, 2))))
    assert result.status.ok, result.message
    if disclaims_optimum(result):
        return
    assert result.log_likelihood.max() >= ll_grid - 1e-7
    assert angle_deg(result.best, w_grid) < 0.01


@pytest.mark.parametrize("name", solver_params())
def test_set_valued_c_plus_is_solved_refused_or_reported(name):
    """Negative binary feedback (|c+| > 1): a solver that takes it reaches the exhaustive
    optimum or says it did not (a non-OPTIMAL status); one that does not refuses clearly."""
    rng = np.random.default_rng(5)
    fs = circle_problem(rng, set_valued=True)
    solver = make(name)
    starts = unit_rows(rng.standard_normal((6, 2)))
    if not solver.handles_set_valued:
        with pytest.raises(io.SolverError, match="several trajectories"):
            solver.fit(fs, starts)
        return
    w_grid, ll_grid = grid_optimum(fs)
    result = solver.fit(fs, starts)
    if result.status is io.SolverStatus.OPTIMAL:
        assert result.log_likelihood.max() >= ll_grid - 1e-6
        assert angle_deg(result.best, w_grid) < 0.05
    else:
        assert result.status in (io.SolverStatus.OPTIMAL_INACCURATE, io.SolverStatus.MAX_ITERATIONS)
        assert result.message


@pytest.mark.parametrize("name", solver_params())
def test_public_checker_passes(name):
    """inquire_opt.testing.check_solver: an unknown option is refused with an error naming
    it, empty feedback returns the starts with status OPTIMAL, unit results, shared statuses,
    the exhaustive-grid and closed-form optima, determinism."""
    # Clarabel's refits of a cached cvxpy problem are warm-started: they differ by ~1e-5
    tolerance = {"clarabel": 1e-4}.get(name, 1e-10)
    report = check_solver(name, determinism_tolerance=tolerance, **TIGHT.get(name, {}))
    assert "an unknown option is refused with an error naming it" in report
    assert "empty feedback gives an OPTIMAL result returning the starts" in report


def test_missing_package_gives_install_command_without_importing():
    class NeedsMissing(WeightSolver):
        name = "needs-missing"
        requires = ("inquire_opt_no_such_module",)
        install = "inquire-opt-no-such-package"

        def fit(self, feedback, starts, *, tol=None):  # pragma: no cover
            raise AssertionError

    assert not NeedsMissing.available()
    with pytest.raises(io.SolverError, match="pip install inquire-opt-no-such-package"):
        NeedsMissing()


def test_status_policy_failure_raises_inaccuracy_warns():
    base = dict(w=np.ones((1, 2)) / math.sqrt(2), log_likelihood=np.zeros(1), iterations=np.ones(1), time=0.0)
    with pytest.raises(io.SolverError, match="ipopt.*failed.*Try --solver gradient-ascent"):
        check_result(io.SolverResult(status=io.SolverStatus.FAILED, solver="ipopt", message="boom", **base))
    with pytest.warns(SolverWarning, match="max_iterations"):
        check_result(io.SolverResult(status=io.SolverStatus.MAX_ITERATIONS, solver="ipopt", **base))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_result(io.SolverResult(status=io.SolverStatus.OPTIMAL, solver="ipopt", **base))


@pytest.mark.skipif(not SOLVERS.get("ipopt").available(), reason="casadi not installed")
def test_ipopt_not_converging_is_reported_and_warns_in_the_belief():
    rng = np.random.default_rng(7)
    _, fs = direction_problem(rng, beta=20.0)
    result = io.make_solver("ipopt", max_iter=1).fit(fs, unit_rows(rng.standard_normal((2, 6))))
    assert result.status is io.SolverStatus.MAX_ITERATIONS
    assert "Maximum_Iterations_Exceeded" in result.message
    sampler = io.make_belief_sampler("restarts", estimate_solver="ipopt", estimate_options={"max_iter": 1})
    with pytest.warns(SolverWarning, match="ipopt"):
        sampler.update(fs, io.Belief.uniform(6, 10, rng), rng)


@pytest.mark.skipif(not SOLVERS.get("ipopt").available(), reason="casadi not installed")
def test_ipopt_builds_once_per_problem_shape():
    rng = np.random.default_rng(8)
    _, fs = direction_problem(rng)
    solver = io.make_solver("ipopt")
    for _ in range(3):
        solver.fit(fs, unit_rows(rng.standard_normal((4, 6))))
    assert solver.builds == 1
    _, other = direction_problem(rng, k=6)
    solver.fit(other, unit_rows(rng.standard_normal((1, 6))))
    assert solver.builds == 2


def test_ipopt_is_silent(capfd):
    if not SOLVERS.get("ipopt").available():
        pytest.skip("casadi not installed")
    rng = np.random.default_rng(9)
    _, fs = direction_problem(rng)
    io.make_solver("ipopt").fit(fs, unit_rows(rng.standard_normal((2, 6))))
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == ""


def test_best_start_is_a_converged_one_and_only_it_is_judged():
    w = unit_rows(np.eye(3)[:3])
    result = io.SolverResult(
        w=w,
        status=io.SolverStatus.MAX_ITERATIONS,
        log_likelihood=np.array([-1.0, -0.5, -2.0]),
        iterations=np.ones(3),
        time=0.0,
        solver="ipopt",
        start_statuses=(io.SolverStatus.OPTIMAL, io.SolverStatus.MAX_ITERATIONS, io.SolverStatus.OPTIMAL),
    )
    assert result.best_index == 0  # start 1 is more likely but did not converge
    np.testing.assert_array_equal(result.best, w[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_result(result, start=0)
    with pytest.warns(SolverWarning):
        check_result(result)
