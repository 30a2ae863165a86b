"""Contract tests over every registered domain, and per-domain optimiser checks.

The contract: features (N, d) finite; a seed fixes states, samples and the
optimiser; samples respect the control bounds; the optimiser's trajectory is
at least as good as the best of a large random sample and the least-optimal
one at most as good as the worst; the oracle's corrections are at least as
good as the query; bad states and weights raise clear errors; ``render``
returns a figure.
"""

from __future__ import annotations

import copy

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from inquire_opt.cli import main  # noqa: E402
from inquire_opt.core.domain import DOMAINS, make_domain  # noqa: E402
from inquire_opt.core.interactions import get_interaction  # noqa: E402
from inquire_opt.errors import ConfigurationError, ShapeError, SolverError  # noqa: E402
from inquire_opt.teachers.oracle import OracleTeacher  # noqa: E402
from inquire_opt.testing import check_domain  # noqa: E402

NAMES = DOMAINS.names()
#: the same, with the gymnasium adapter's slow simulations (Pendulum, ~1 min each under load) marked slow:
#: tests/test_gymnasium.py covers the adapter's optimiser and oracle at a small size by default
NAMES_SLOW_GYM = [pytest.param(n, marks=pytest.mark.slow) if n == "gymnasium" else n for n in NAMES]
#: sample sizes for the "better than random" checks (Lunar Lander rollouts cost ~3 ms)
BIG = {"lander": 150, "gymnasium": 150}  # their rollouts are real simulations
_CACHE: dict = {}


def domain(name):
    if name not in _CACHE:
        _CACHE[name] = make_domain(name)
    return _CACHE[name]


def rng(seed=0):
    return np.random.default_rng(seed)


def test_every_domain_of_the_issue_is_registered():
    assert {"parameter-estimation", "lds", "lander", "pizza"} <= set(NAMES)


def bounds_ok(name, d, samples):
    if name == "parameter-estimation":
        return np.allclose(np.linalg.norm(samples.phi, axis=1), 1.0)
    if name == "pizza":
        return np.all(np.linalg.norm(samples.controls, axis=1) <= d.reach + 1e-12)
    return np.all(np.abs(samples.controls) <= 1.0)


@pytest.mark.parametrize("name", NAMES)
def test_features_shape_finite_and_weights_unit(name):
    d = domain(name)
    # the public checker: (N, d) finite features, unit weights of shape (d,), states, weights
    # and samples deterministic under a seed and changing with it, distances, weight shapes
    # (the optimiser is checked at scale below)
    report = check_domain(d, n=40, seed=1, optimiser=False)
    assert "sample_trajectories changes with the seed" in report
    g = rng(1)
    t = d.sample_trajectories(d.random_state(g), 40, g)
    assert np.ptp(t.phi, axis=0).max() > 0  # samples differ
    assert bounds_ok(name, d, t)


@pytest.mark.parametrize("name", NAMES)
def test_determinism_under_a_seed(name):
    d = domain(name)
    a, b = rng(7), rng(7)
    sa, sb = d.random_state(a), d.random_state(b)
    np.testing.assert_array_equal(d.sample_trajectories(sa, 20, a).phi, d.sample_trajectories(sb, 20, b).phi)
    w = d.random_weights(a)
    # stronger than check_domain's rule: the optimiser does not even depend on the rng
    np.testing.assert_array_equal(d.optimal_trajectory(sa, w, rng(1)).phi, d.optimal_trajectory(sb, w, rng(2)).phi)


@pytest.mark.parametrize("name", NAMES_SLOW_GYM)
def test_optimiser_beats_a_large_random_sample(name):
    d = domain(name)
    g = rng(3)
    w_star = d.random_weights(g)
    for k in range(2 if name == "lander" else 3):
        state = d.random_state(g)
        w = w_star if k == 0 else d.random_weights(g) * (1 if k == 1 else -1)
        r = d.sample_trajectories(state, BIG.get(name, 2000), g).phi @ w
        best, worst = d.optimal_trajectory(state, w, g), d.least_optimal_trajectory(state, w, g)
        assert best.reward(w) >= r.max() - 1e-9, (state, w)
        assert worst.reward(w) <= r.min() + 1e-9, (state, w)
        assert best.phi.shape == (d.dim,) and np.all(np.isfinite(best.phi))


@pytest.mark.parametrize("name", NAMES_SLOW_GYM)
def test_oracle_corrections_and_demonstrations(name):
    d = domain(name)
    g = rng(4)
    w = d.random_weights(g)
    state = d.random_state(g)
    n = 30 if name == "lander" else 200
    # resample="query": each answer draws its T' from the stream, so the replay below sees it
    teacher = OracleTeacher(d, w, n_trajectories=n, max_rejection_rounds=d.rejection_rounds, resample="query")
    samples = d.sample_trajectories(state, n, g)
    corr = get_interaction("correction")
    order = np.argsort(samples.phi @ w)
    for index in (order[0], order[n // 2], order[-1]):  # worst, median and best query
        query = corr.make_query(int(index), samples)
        answer = teacher.answer(query, g)
        assert answer.reward(w) >= query.trajectories[0].reward(w)
        if index != order[-1]:
            assert answer.reward(w) > query.trajectories[0].reward(w)
    if "demonstration" in d.interactions:
        demo = get_interaction("demonstration").make_query(0, samples)
        # the paper's oracle (Eq. 68): the best of its own fresh sample set T'
        replay = copy.deepcopy(g)
        own = d.sample_trajectories(state, n, replay)
        shown = teacher.answer(demo, g)
        np.testing.assert_array_equal(shown.phi, own.phi[int(np.argmax(own.phi @ w))])
        # "query": the best of the learner's own sample set T (one of the alternatives it compares with)
        best_of_query = OracleTeacher(d, w, n_trajectories=n, demonstration="query").answer(demo, g)
        np.testing.assert_array_equal(best_of_query.phi, samples.phi[int(np.argmax(samples.phi @ w))])
        # the optimiser's demonstration (a named option) beats every sample
        optimal = OracleTeacher(d, w, n_trajectories=n, demonstration="optimal").answer(demo, g)
        assert optimal.reward(w) >= (samples.phi @ w).max()


@pytest.mark.parametrize("name", [n for n in NAMES if n != "parameter-estimation"])
def test_bad_state_and_weights_raise_clear_errors(name):
    d = domain(name)
    bad = {"lds": np.full(4, 1e3), "pizza": np.zeros((2, 2)), "lander": -1, "gymnasium": -1}[name]
    with pytest.raises(ConfigurationError, match="state"):
        d.sample_trajectories(bad, 10, rng())
    with pytest.raises(ConfigurationError, match="state"):
        d.optimal_trajectory(bad, d.random_weights(rng()), rng())
    with pytest.raises(ShapeError):
        d.optimal_trajectory(d.random_state(rng()), np.ones(d.dim + 1), rng())


@pytest.mark.parametrize("name", NAMES)
def test_render_returns_a_figure(name):
    d = domain(name)
    g = rng(5)
    state = d.random_state(g)
    t = d.sample_trajectories(state, 2, g)[0]
    fig = d.render(t, w=d.random_weights(g))
    assert isinstance(fig, matplotlib.figure.Figure) and fig.axes
    assert "reward" in " ".join([fig.axes[0].get_title()] + [t.get_text() for t in fig.texts])
    plt.close(fig)


# ---------------------------------------------------------------- linear system


def grid_optimum(d, x0, w, levels, centre=None):
    """(max, argmax) over every control sequence with entry i in ``centre[i] + levels``
    (clipped to [-1, 1]), by exhaustive search."""
    k = d.n_segments * d.n_u
    centre = np.zeros(k) if centre is None else centre.ravel()
    axes = [np.unique(np.clip(c + levels, -1.0, 1.0)) for c in centre]
    sizes = np.array([len(a) for a in axes])
    total = int(np.prod(sizes))
    best, arg = -np.inf, None
    for start in range(0, total, 500_000):
        digits = np.array(np.unravel_index(np.arange(start, min(total, start + 500_000)), sizes)).T
        u = np.stack([axes[i][digits[:, i]] for i in range(k)], axis=1).reshape(-1, d.n_segments, d.n_u)
        r = d.simulate(x0, u)[0] @ w
        i = int(np.argmax(r))
        if r[i] > best:
            best, arg = float(r[i]), u[i]
    return best, arg


def lds_weights(g):
    return np.concatenate([g.uniform(0.0, 1.0, 4), g.normal(0.0, 0.5, 4)])


def test_lds_ipopt_agrees_with_exhaustive_grid_search_one_segment():
    """One segment of 4 steps (4 controls): exhaustive search on the grid of step 0.05
    (41^4 = 2.8M sequences), refined by a second exhaustive search of step 0.005 over
    the coarse cell around its best point (21^4).  IPOPT must never be below the search
    (by more than 1e-9) and agree with it to 1e-4 (the fine grid's resolution)."""
    from inquire_opt.domains.lds import LinearDynamicalSystem

    d = LinearDynamicalSystem(n_segments=1, hold=4, x0_low=-2.0, x0_high=2.0)
    g = rng(11)
    for _ in range(2):
        x0, w = d.random_state(g), lds_weights(g)
        _, coarse = grid_optimum(d, x0, w, np.linspace(-1, 1, 41))
        r_grid, _ = grid_optimum(d, x0, w, np.linspace(-0.05, 0.05, 21), centre=coarse)
        r_opt = d.optimal_trajectory(x0, w).reward(w)
        assert r_grid - 1e-9 <= r_opt <= r_grid + 1e-4


@pytest.mark.slow  # ~17 s; the one-segment grid check stays in the default run
def test_lds_ipopt_is_at_least_the_global_grid_optimum_two_segments():
    """Two segments: 8 controls on the grid {-1, -2/3, ..., 1} (7^8 = 5.8M sequences);
    IPOPT's multi-start optimum is never below the exhaustive search's."""
    from inquire_opt.domains.lds import LinearDynamicalSystem

    d = LinearDynamicalSystem(n_segments=2, hold=3, x0_low=-2.0, x0_high=2.0)
    g = rng(12)
    x0, w = d.random_state(g), lds_weights(g)
    r_grid, _ = grid_optimum(d, x0, w, np.linspace(-1, 1, 7))
    assert d.optimal_trajectory(x0, w).reward(w) >= r_grid - 1e-9


def test_lds_solver_is_built_once_and_beats_sampling_widely():
    from inquire_opt.domains.lds import LinearDynamicalSystem

    d = LinearDynamicalSystem()
    g = rng(13)
    w = d.random_weights(g)
    for _ in range(3):
        s = d.random_state(g)
        assert d.optimal_trajectory(s, w).reward(w) > 1.2 * (d.sample_trajectories(s, 1000, g).phi @ w).max()
    assert d.stats["solver_builds"] == 1 and d.stats["optimizer_calls"] == 3


def test_lds_failed_optimisation_falls_back_visibly_or_raises():
    from inquire_opt.domains.lds import LinearDynamicalSystem

    g = rng(14)
    d = LinearDynamicalSystem(max_iter=1)
    s, w = d.random_state(g), d.random_weights(g)
    t = d.optimal_trajectory(s, w)
    assert d.stats["optimizer_fallbacks"] == 1 and np.all(np.isfinite(t.phi))
    with pytest.raises(SolverError, match="IPOPT failed"):
        LinearDynamicalSystem(max_iter=1, on_failure="raise").optimal_trajectory(s, w)


def test_lds_unstable_simulation_raises():
    from inquire_opt.domains.lds import LinearDynamicalSystem

    d = LinearDynamicalSystem()
    d.Ad = 2.0 * np.eye(4)  # a corrupted, unstable discretisation
    with pytest.raises(SolverError, match="unstable"):
        d.sample_trajectories(d.random_state(rng()), 5, rng())


def test_lds_dynamics_follow_python_control_discretisation():
    from scipy.linalg import expm

    d = make_domain("lds", seed=3)
    assert abs(np.max(np.linalg.eigvals(d.A).real)) < 1e-12  # marginal: the slowest mode neither decays nor grows
    stable = make_domain("lds", seed=3, dynamics="stable")
    assert np.max(np.linalg.eigvals(stable.A).real) <= -0.01 + 1e-12
    np.testing.assert_allclose(d.Ad, expm(d.A * d.dt), atol=1e-10)
    t = d.sample_trajectories(d.random_state(rng()), 3, rng())
    x1 = d.Ad @ t.states[0, 0] + d.Bd @ t.controls[0, 0]
    np.testing.assert_allclose(t.states[0, 1], x1)


def _dominations(d, pairs: int = 8, n: int = 1000):
    """Over ``pairs`` (state, w*) draws: how often zero control, and how often the optimum,
    is at least as good as every one of n random samples in every feature."""
    g = rng(11)
    zero_wins = optimum_wins = 0
    for _ in range(pairs):
        x0, w = d.random_state(g), d.random_weights(g)
        samples = d.sample_trajectories(x0, n, g)
        zero = d.trajectories(x0, np.zeros((1, d.n_segments, d.n_u))).phi[0]
        optimum = d.optimal_trajectory(x0, w, g).phi
        zero_wins += bool(np.all(zero[None] >= samples.phi))
        optimum_wins += bool(np.all(optimum[None] >= samples.phi))
    return zero_wins, optimum_wins


def _closeness_correlation(d, states: int = 8, n: int = 1000) -> float:
    """The mean absolute pairwise correlation of the four closeness features over random
    samples, averaged over ``states`` random states."""
    g = rng(12)
    values = []
    for _ in range(states):
        phi = d.sample_trajectories(d.random_state(g), n, g).phi[:, : d.n_x]
        values.append(np.abs(np.corrcoef(phi.T))[np.triu_indices(d.n_x, 1)].mean())
    return float(np.mean(values))


def test_lds_closeness_features_are_not_collinear():
    """Answers can tell the closeness weights apart only if the closeness features of the
    samples vary apart.  With strong coupling (the earlier defaults) the slowest mode carries
    the state along one direction and they move together; every agent then levelled off
    0.08-0.15 from w*.  Measured: 0.21 at the defaults, 0.92 with the old coupling."""
    assert _closeness_correlation(make_domain("lds")) < 0.4
    assert _closeness_correlation(make_domain("lds", a_scale=0.2, control_gain=0.1)) > 0.8


def test_lds_control_matters():
    """Left alone the state does not reach the goal, and reaching it costs effort: zero
    control never beats every random sample in every feature, and the optimum does in a
    minority of draws (measured: 3 of 8).  At the reference's B = I with stable dynamics and
    starts in [0, 15]^4 the optimum dominates the samples in every draw, so a true optimum
    scored against the samples says almost nothing about w."""
    zero, optimum = _dominations(make_domain("lds", n_starts=2))
    assert zero == 0 and optimum <= 3
    zero_old, optimum_old = _dominations(
        make_domain("lds", n_starts=2, dynamics="stable", control_gain=1.0, x0_high=15.0), pairs=4
    )
    assert optimum_old == 4


# ---------------------------------------------------------------- pizza


def test_pizza_branch_and_bound_matches_a_dense_grid():
    d = make_domain("pizza")
    g = rng(21)
    xs = np.linspace(-d.reach, d.reach, 801)
    grid = np.array(np.meshgrid(xs, xs)).reshape(2, -1).T
    grid = grid[np.linalg.norm(grid, axis=1) <= d.reach]
    for w in (d.random_weights(g), g.normal(size=4), g.normal(size=4)):
        s = d.random_state(g)
        r = d.features(s.toppings, grid) @ w
        best = d.optimal_trajectory(s, w).reward(w)
        # within tol of the global max, so >= any grid point; the grid (step 0.0375 cm) comes close
        assert r.max() - d.tol <= best <= r.max() + 0.01
        assert d.least_optimal_trajectory(s, w).reward(w) <= r.min() + d.tol


def test_pizza_flat_objective_reports_its_gap():
    from inquire_opt.domains.pizza import PizzaArrangement, PizzaState

    s = PizzaState(np.array([[0.0, 0.0], [5.0, 5.0]]))
    w = np.array([0.0, 0.0, 0.0, -1.0])  # every point 4 cm from its nearest topping is optimal
    d = PizzaArrangement(max_boxes=2000)
    t = d.optimal_trajectory(s, w)
    assert d.stats["optimizer_gap_exceeded"] == 1 and t.reward(w) > -1e-3
    with pytest.raises(SolverError, match="gap"):
        PizzaArrangement(max_boxes=2000, on_failure="raise").optimal_trajectory(s, w)


# ---------------------------------------------------------------- lander


def test_lander_rollouts_are_deterministic_and_of_any_length():
    d = domain("lander")
    g = rng(31)
    s = d.random_state(g)
    t = d.sample_trajectories(s, 12, g)
    lengths = set()
    for i in range(len(t)):
        phi, obs, outcome = d.rollout(s, t.controls[i])
        np.testing.assert_array_equal(phi, t.phi[i])  # a replay gives the same features
        assert outcome in ("crashed", "left", "rested", "timeout")
        lengths.add(len(obs))
    assert len(lengths) > 1 and max(lengths) <= d.max_frames + 1
    hover = np.tile([0.5, 0.0], (d.n_segments, 1))  # a long episode
    assert np.all(np.isfinite(d.rollout(s, hover)[0]))


def test_lander_optimiser_is_a_pure_function_and_caches_the_pool_only():
    from inquire_opt.domains.lander import LunarLanderDomain

    d = LunarLanderDomain(pool_size=40, cem_iterations=2, cem_population=10)
    s, w = 17, d.random_weights(rng())
    a = d.optimal_trajectory(s, w, rng(1))
    b = d.optimal_trajectory(s, w, rng(2))
    np.testing.assert_array_equal(a.phi, b.phi)
    assert d.stats["pool_builds"] == 1
    # fresh samples are fresh: two draws differ, and neither is the pool
    s1, s2 = d.sample_trajectories(s, 5, rng(1)), d.sample_trajectories(s, 5, rng(2))
    assert not np.array_equal(s1.controls, s2.controls)
    assert not np.any(np.isin(s1.controls, d._pool(s)[0]))


# ---------------------------------------------------------------- CLI


@pytest.mark.parametrize("name, extra", [("lds", []), ("pizza", ["--static-state"])])
def test_cli_runs_every_agent_on_the_robot_domains(tmp_path, capsys, name, extra):
    small = ["-N", "20", "-M", "8", "--queries", "2", "--runs", "1", "--tests", "2", "--quiet"]
    assert main(["run", "--domain", name, *small, *extra, "--out", str(tmp_path / name)]) == 0
    printed = capsys.readouterr().out
    for agent in ("inquire", "demo-only", "preferences-only", "corrections-only", "binary-only"):
        assert f"| {agent} |" in printed


@pytest.mark.slow
def test_cli_runs_the_lander(tmp_path, capsys):
    small = ["-N", "10", "-M", "8", "--queries", "2", "--runs", "1", "--tests", "1", "--quiet"]
    assert main(["run", "--domain", "lander", *small, "--out", str(tmp_path / "lander")]) == 0
    assert "| inquire |" in capsys.readouterr().out


@pytest.mark.slow
def test_lander_simplified_model_fits_the_simulator_and_plans_within_bounds():
    from inquire_opt.domains.lander import LunarLanderDomain

    d = LunarLanderDomain(pool_size=20, cem_iterations=1, cem_population=4, warm_start="casadi")
    m = d.model
    assert m.residual < 0.02  # one-frame velocity error, in observation units
    assert m.B[1, 6] < 0 and m.B[1, 1] > 0  # gravity pulls down, the main engine pushes up
    s, w = 5, d.random_weights(rng())
    plans = m.plans(d._pool(s)[2], w)
    assert plans.shape[1:] == (d.n_segments, 2) and np.all(np.abs(plans) <= 1.0)

    from inquire_opt.solvers.trajectory import IPOPT_OK

    def solved():  # plans IPOPT solved so far (under load a solve may hit its wall-time cap and be dropped)
        return sum(v for k, v in m.stats.items() if k.removeprefix("plan_") in IPOPT_OK)

    before = solved()
    best = d.optimal_trajectory(s, w)
    assert best.reward(w) >= (d._pool(s)[1] @ w).max()
    assert d.stats["optimizer_plans"] == solved() - before  # every solved plan was tried on the simulator
