"""Belief samplers: Metropolis is a correct posterior sampler, and no belief collapses.

The collapse trap: M exact MLE solves from random starts land on one point, so
every query's information gain is ~0 and learning stops.  The tests pin both
sides: the paper's early-stopped restarts and Metropolis keep a spread after
20 queries and keep finding informative queries with every weight solver;
restarts whose samples are solved exactly (IPOPT) collapse.
"""

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.learning.weight_solvers import SOLVERS, SolverWarning

AVAILABLE = [n for n in SOLVERS if SOLVERS.get(n).available()]


def test_metropolis_matches_the_exact_posterior_on_the_circle():
    rng = np.random.default_rng(0)
    sets = [(rng.standard_normal((1, 2)), rng.standard_normal((1, 2))) for _ in range(4)]
    fs = io.FeedbackSet.from_sets(sets, beta=3.0)
    theta = np.linspace(0, 2 * np.pi, 20_000, endpoint=False)
    grid = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    post = np.exp(fs.log_likelihood(grid))
    post /= post.sum()
    exact = {"cos": post @ grid[:, 0], "sin": post @ grid[:, 1], "cos2": post @ np.cos(2 * theta)}
    sampler = io.make_belief_sampler("metropolis", tune=100, draws=150)
    belief = sampler.update(fs, io.Belief.uniform(2, 4000, rng), rng)
    w = belief.omega
    angles = np.arctan2(w[:, 1], w[:, 0])
    got = {"cos": w[:, 0].mean(), "sin": w[:, 1].mean(), "cos2": np.cos(2 * angles).mean()}
    for key in exact:
        assert got[key] == pytest.approx(exact[key], abs=0.04), key
    assert 0.1 < belief.info["acceptance_rate"] < 0.7


def test_metropolis_reports_acceptance_and_carries_its_step_over():
    rng = np.random.default_rng(1)
    fs = io.FeedbackSet.from_sets([(rng.standard_normal((1, 5)), rng.standard_normal((1, 5)))], beta=20.0)
    sampler = io.make_belief_sampler("metropolis")
    first = sampler.update(fs, io.Belief.uniform(5, 50, rng), rng)
    second = sampler.update(fs, first, rng)
    assert 0 < first.info["acceptance_rate"] < 1
    assert (
        second.info["scale"] != sampler.config["initial_scale"]
        or first.info["scale"] != sampler.config["initial_scale"]
    )
    with pytest.raises(io.ConfigurationError, match="target_accept"):
        io.make_belief_sampler("metropolis", target_accept=1.5)
    with pytest.raises(io.ConfigurationError, match="unknown option"):
        io.make_belief_sampler("metropolis", steps=3)


def run_inquire(belief, solver, queries=20, n=150, m=100, seed=2, **options):
    rng = np.random.default_rng(seed)
    domain = io.make_domain("parameter-estimation")
    w_star = domain.random_weights(rng)
    teacher = io.OracleTeacher(domain, w_star, n_trajectories=300)
    sampler = io.make_belief_sampler(belief, estimate_solver=solver, **options)
    agent = io.make_agent(
        "inquire", domain, sizes=io.SampleSizes(n_trajectories=n, n_weights=m), belief_sampler=sampler
    )
    b = agent.reset(rng)
    for _ in range(queries):
        selection = agent.select(None, rng)
        b = agent.learn(selection.query, teacher.answer(selection.query, rng), rng)
    last = agent.select(None, rng)  # the 21st query: is there still something to learn?
    return b, last, w_star


@pytest.mark.parametrize("belief", ["metropolis", "restarts"])
@pytest.mark.parametrize("solver", AVAILABLE)
def test_beliefs_keep_their_spread_and_informative_queries_after_20_queries(belief, solver):
    if solver == "clarabel":
        # binary feedback (c+ = q against 1000 fresh samples) puts the ball optimum inside
        # the sphere: Clarabel's estimate is not certified, and it says so every time
        with pytest.warns(SolverWarning, match="not certified"):
            b, last, w_star = run_inquire(belief, solver)
    else:
        b, last, w_star = run_inquire(belief, solver)
    # measured (seed 2, N=150, M=100, every solver): spread metropolis 0.50, restarts 0.16;
    # gain of the 21st query 0.89 and 0.45 nats
    assert b.spread > (0.2 if belief == "metropolis" else 0.02)
    assert last.value > 0.1
    assert np.arccos(np.clip(b.w_hat @ w_star, -1, 1)) / np.pi < 0.2


@pytest.mark.skipif("ipopt" not in AVAILABLE, reason="casadi not installed")
# a start or two may hit max_iter
@pytest.mark.filterwarnings("ignore::inquire_opt.learning.weight_solvers.SolverWarning")
def test_exact_solves_from_random_starts_collapse():
    """Do not reintroduce this: M restarts solved exactly give M copies of the MLE."""
    b, last, _ = run_inquire("restarts", "ipopt", queries=8, sample_solver="ipopt")
    assert b.spread < 1e-3
    assert last.value < 1e-3
