"""The fast lander simulator against gymnasium's environment: the same observations, bit for bit."""

from __future__ import annotations

import warnings
from collections import Counter

import numpy as np
import pytest

from inquire_opt.domains.lander import LunarLanderDomain
from inquire_opt.domains.lander_fast import FastLander
from inquire_opt.errors import ConfigurationError, ShapeError


def _controls(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform controls (the domain's samples) mixed with throttled descents (which land
    and come to rest), constant levels and the action thresholds exactly (0, +-0.5, +-1)."""
    u = rng.uniform(-1.0, 1.0, (n, 10, 2))
    k = n // 4
    u[:k, :, 0] = rng.uniform(0.0, 1.0, (k, 10))
    u[:k, :, 1] = rng.uniform(-0.7, 0.7, (k, 10))
    edges = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
    u[k : 2 * k] = rng.choice(edges, (k, 10, 2))
    u[2 * k : 3 * k, :, 0] = rng.uniform(-0.3, 0.3, (k, 10))  # engine on and off
    u[2 * k : 3 * k, :, 1] = rng.uniform(-0.5, 0.5, (k, 10))
    return u


@pytest.fixture(scope="module")
def reference():
    return LunarLanderDomain(simulator="gymnasium")


def _compare(reference, fast, pairs):
    outcomes, worst = Counter(), []
    for state, u in pairs:
        phi, obs, outcome = reference.rollout(state, u)
        fast_obs, fast_outcome = fast.run(state, u, full=True)
        assert fast_obs.dtype == np.float32 and fast_obs.shape == obs.shape, (state, fast_obs.shape, obs.shape)
        # bit for bit: the float32 observations as integers
        assert np.array_equal(fast_obs.view(np.int32), obs.astype(np.float32).view(np.int32)), state
        assert fast_outcome == outcome
        outcomes[outcome] += 1
        worst.append(len(obs))
    return outcomes, worst


@pytest.mark.slow  # ~20 s; test_a_lander_unit_has_the_same_records_with_either_simulator stays in the default run
def test_fast_rollouts_equal_gymnasiums_bit_for_bit(reference):
    """1200 control sequences (uniform, throttled, thresholds, hovering) from 8 states (incl. the extreme seeds), visited interleaved
    so the per-state worlds are reused out of order and evicted (cache of 3)."""
    rng = np.random.default_rng(2022)
    states = [0, 1, 7, 12345, 987654321, 2**31 - 1, int(rng.integers(0, 2**31 - 1)), int(rng.integers(0, 2**31 - 1))]
    controls = _controls(rng, 1200)
    pairs = [(states[int(rng.integers(len(states)))], u) for u in controls]
    fast = FastLander(reference.max_frames, reference.frames_per_segment, cache=3)
    outcomes, lengths = _compare(reference, fast, pairs)
    # the comparison covers every way an episode ends, and episodes of many lengths
    assert {"crashed", "left"} <= set(outcomes), outcomes
    assert min(lengths) < 100 < 200 < max(lengths)


def test_landings_that_come_to_rest_equal_gymnasiums(reference):
    """Leg contacts and sleeping: gymnasium's heuristic pilot lands from 8 states; its
    actions, replayed one per frame (and with noise added), are compared as above."""
    with warnings.catch_warnings():  # Box2D's bindings warn while importing; as errors they crash the interpreter
        warnings.simplefilter("ignore", DeprecationWarning)
        from gymnasium.envs.box2d.lunar_lander import heuristic

    per_frame = LunarLanderDomain(n_segments=reference.max_frames, frames_per_segment=1, simulator="gymnasium")
    env = per_frame._make_env()
    rng = np.random.default_rng(11)
    pairs = []
    for state in range(8):
        o, _ = env.reset(seed=state)
        u = np.zeros((per_frame.n_segments, 2))
        for f in range(per_frame.n_segments):
            u[f] = np.clip(heuristic(env, o), -1.0, 1.0)
            o, _, terminated, _, _ = env.step(u[f].astype(np.float32))
            if terminated:
                break
        pairs.append((state, u))
        pairs += [(state, np.clip(u + rng.normal(0.0, 0.15, u.shape), -1.0, 1.0)) for _ in range(12)]
    fast = FastLander(per_frame.max_frames, 1)
    outcomes, _ = _compare(per_frame, fast, pairs)
    assert outcomes["rested"] >= 8, outcomes


def test_fresh_worlds_equal_gymnasiums_too(reference):
    rng = np.random.default_rng(7)
    fast = FastLander(reference.max_frames, reference.frames_per_segment, reuse_world=False)
    _compare(reference, fast, [(int(s), u) for s, u in zip(rng.integers(0, 2**31 - 1, 150), _controls(rng, 150))])


def test_the_domain_gives_the_same_features_and_optimum_with_either_simulator(reference):
    fast = LunarLanderDomain(pool_size=30, cem_iterations=1, cem_population=6)
    slow = LunarLanderDomain(pool_size=30, cem_iterations=1, cem_population=6, simulator="gymnasium")
    rng = np.random.default_rng(3)
    a = fast.sample_trajectories(4242, 60, np.random.default_rng(5))
    b = slow.sample_trajectories(4242, 60, np.random.default_rng(5))
    assert np.array_equal(a.phi, b.phi)
    w = rng.normal(size=4)
    w /= np.linalg.norm(w)
    ta, tb = fast.optimal_trajectory(99, w), slow.optimal_trajectory(99, w)
    assert (
        np.array_equal(ta.controls, tb.controls)
        and np.array_equal(ta.phi, tb.phi)
        and np.array_equal(ta.states, tb.states)
    )


def test_a_different_state_or_control_changes_the_observations(reference):
    """The comparison above can fail: another seed, or one control changed by one float32
    step, gives other observations."""
    fast = FastLander(reference.max_frames, reference.frames_per_segment)
    u = np.full((10, 2), 0.75)
    obs = fast.run(5, u)[0]
    assert not np.array_equal(obs, fast.run(6, u)[0][: len(obs)])
    v = u.copy()
    v[0, 0] = np.nextafter(np.float32(0.75), np.float32(1.0))
    other = fast.run(5, v)[0]
    assert not (len(other) == len(obs) and np.array_equal(other, obs))


def test_the_simulator_option_is_checked():
    with pytest.raises(ConfigurationError, match="simulator"):
        LunarLanderDomain(simulator="mujoco")


def test_a_lander_unit_has_the_same_records_with_either_simulator():
    """Item 1 changes no record: a learning run with the fast simulator equals one on gymnasium's."""
    import inquire_opt as io
    from inquire_opt.running.experiment import Unit, run_unit

    small = {"pool_size": 12, "cem_iterations": 1, "cem_population": 4}
    records = []
    for simulator in ("fast", "gymnasium"):
        config = io.ExperimentConfig(
            domain="lander",
            n_trajectories=15,
            n_weights=8,
            n_queries=3,
            runs=1,
            n_test_states=2,
            performance="samples",
            seed=2,
            agents=("corrections-only",),
            domain_options={**small, "simulator": simulator},
        ).resolve()
        records.append(run_unit(config, Unit("corrections-only", 0, 0))[0])
    assert records[0] == records[1]


def test_the_domain_pickles_after_rollouts():
    import pickle

    d = LunarLanderDomain()
    u = np.full((10, 2), 0.3)
    _, obs, _ = d.rollout(3, u)
    again = pickle.loads(pickle.dumps(d))
    assert np.array_equal(again.rollout(3, u)[1], obs)


def test_controls_are_checked_one_by_one_and_as_a_batch():
    """A rollout and a batch of rollouts refuse controls of the wrong shape or out of [-1, 1]
    with the same errors; the batch's features are its rollouts' features."""
    domain = LunarLanderDomain()
    u = np.random.default_rng(4).uniform(-1.0, 1.0, (3, domain.n_segments, domain.n_u))
    np.testing.assert_array_equal(domain.rollout_features(5, u), np.array([domain.rollout(5, x)[0] for x in u]))
    with pytest.raises(ShapeError, match=r"\(10, 2\)"):
        domain.rollout(5, u[0, :4])
    with pytest.raises(ShapeError, match=r"\(N, 10, 2\)"):
        domain.rollout_features(5, u[0])
    with pytest.raises(ShapeError, match=r"\(N, 10, 2\)"):
        domain.rollout_features(5, u[:, :4])
    for bad in (np.nan, 1.5):
        v = u.copy()
        v[2, 3, 1] = bad
        with pytest.raises(ConfigurationError, match=r"finite and lie in \[-1, 1\]"):
            domain.rollout_features(5, v)
        with pytest.raises(ConfigurationError, match=r"finite and lie in \[-1, 1\]"):
            domain.rollout(5, v[2])
