"""The gymnasium adapter (issue 25): environments defined here, not taken from gymnasium's registry.

``ToyBox`` is a point mass on a line pushed by a bounded force (a ``Box`` action space with
bounds [-3, 3], rendering ``rgb_array`` frames); ``ToyDiscrete`` the same with three discrete
pushes and no rendering; ``ToyMulti`` with a ``MultiDiscrete`` action; ``Noisy`` draws
unseeded noise, which the adapter must refuse.  The module registers ``InquireToyBox-v0`` and
``InquireToyDiscrete-v0`` when imported, so ``env=tests.test_gymnasium:InquireToyBox-v0``
(gymnasium's ``module:EnvId``) makes them in any process, as a user's module would.
"""

from __future__ import annotations

import json
import pickle
import time

import gymnasium as gym
import matplotlib
import numpy as np
import pytest
from gymnasium import spaces

matplotlib.use("Agg")

from inquire_opt.cli import main  # noqa: E402
from inquire_opt.core.domain import make_domain  # noqa: E402
from inquire_opt.domains.gymnasium import GymnasiumDomain  # noqa: E402
from inquire_opt.errors import ConfigurationError, ShapeError  # noqa: E402
from inquire_opt.testing import check_domain  # noqa: E402

HERE = "tests.test_gymnasium"


class ToyBox(gym.Env):
    """x'' = force / 4 - 0.05 x' with the force in [-3, 3]; starts at x0 ~ U(-1, 1) from the seed;
    the episode ends (terminated) when |x| > 4."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, render_mode=None, n_actions: int = 1):
        self.render_mode = render_mode
        self.action_space = self._actions(n_actions)
        self.observation_space = spaces.Box(-np.inf, np.inf, (2,), np.float32)
        self.x = self.v = 0.0

    def _actions(self, n):
        return spaces.Box(-3.0, 3.0, (n,), np.float32)

    def _force(self, action) -> float:
        return float(np.sum(action))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.v = float(self.np_random.uniform(-1, 1)), 0.0
        return np.array([self.x, self.v], dtype=np.float32), {}

    def step(self, action):
        self.v += 0.05 * (self._force(action) / 4 - 0.05 * self.v)
        self.x += 0.05 * self.v
        obs = np.array([self.x, self.v], dtype=np.float32)
        return obs, -abs(self.x), abs(self.x) > 4, False, {}

    def render(self):
        img = np.full((24, 48, 3), 255, dtype=np.uint8)
        col = int(np.clip((self.x + 4) / 8 * 47, 0, 47))
        img[8:16, col] = (200, 30, 30)
        return img


class ToyDiscrete(ToyBox):
    metadata = {"render_modes": []}

    def _actions(self, n):
        return spaces.Discrete(3)

    def _force(self, action) -> float:
        return 3.0 * (int(action) - 1)


class ToyMulti(ToyBox):
    def _actions(self, n):
        return spaces.MultiDiscrete([3, 2])

    def _force(self, action) -> float:
        return 3.0 * (int(action[0]) - 1) * (1 + int(action[1]))


class Noisy(ToyBox):
    def step(self, action):
        obs, r, term, trunc, info = super().step(action)
        return obs + np.float32(np.random.default_rng().normal()), r, term, trunc, info


class DictActions(ToyBox):
    def _actions(self, n):
        return spaces.Dict({"push": spaces.Box(-1, 1, (1,))})


def toy_features(observations, actions):
    """Near the origin, slow, little force, and ends right of the start."""
    x, v = observations[1:, 0], observations[1:, 1]
    a = np.asarray(actions, dtype=float).reshape(len(actions), -1)
    return np.array(
        [
            np.mean(np.exp(-np.abs(x))),
            np.mean(np.exp(-np.abs(v))),
            np.mean(np.exp(-np.abs(a))),
            np.tanh(observations[-1, 0] - observations[0, 0]),
        ]
    )


toy_features.feature_names = ["near 0", "slow", "little force", "moves right"]

for _id, _cls in (("InquireToyBox-v0", "ToyBox"), ("InquireToyDiscrete-v0", "ToyDiscrete")):
    if _id not in gym.registry:
        gym.register(_id, entry_point=f"{HERE}:{_cls}", max_episode_steps=60)

SMALL = {"pool_size": 30, "cem_iterations": 3, "cem_population": 16}


def toy(cls=ToyBox, **options):
    return GymnasiumDomain(env=cls, features=toy_features, horizon=60, segments=6, **{**SMALL, **options})


@pytest.fixture(scope="module")
def box():
    return toy()


@pytest.fixture(scope="module")
def discrete():  # the default budget: at SMALL's a pool of 30 can lose to the best of 12 fresh samples
    return GymnasiumDomain(env=ToyDiscrete, features=toy_features, horizon=60, segments=6)


def test_box_domain_passes_the_checker_and_maps_controls_onto_the_bounds(box):
    report = check_domain(box, n=12, seed=3)
    assert "optimal_trajectory scores at least the best sample" in report
    assert box.dim == 4 and box.feature_names[0] == "near 0" and box.controls.kind == "box"
    t = box.sample_trajectories(box.random_state(np.random.default_rng(0)), 20, np.random.default_rng(1))
    assert t.controls.shape == (20, 6, 1) and np.all(np.abs(t.controls) <= 1)
    # U = -1, 0, 1 are the forces -3, 0, 3: the actions the environment received
    _, _, actions = box.rollout(5, np.array([[-1.0], [0.0], [1.0], [1.0], [0.0], [-1.0]]))
    np.testing.assert_array_equal(actions[[0, 10, 20, 59], 0], np.float32([-3, 0, 3, -3]))
    assert actions.dtype == np.float32 and actions.shape == (60, 1)


def test_discrete_domain_passes_the_checker_with_integer_controls(discrete):
    check_domain(discrete, n=12, seed=4)
    g = np.random.default_rng(2)
    t = discrete.sample_trajectories(9, 50, g)
    assert set(np.unique(t.controls)) <= {0.0, 1.0, 2.0} and len(np.unique(t.controls)) == 3
    d = discrete.distance(t, t[0])
    assert d[0] == 0 and np.all((0 <= d) & (d <= 1))
    np.testing.assert_allclose(d, np.mean(t.controls != t.controls[0], axis=(1, 2)))
    near = discrete.neighbours(t[0], 30, g, scale=0.1)
    changed = np.sum(near.controls != t.controls[0], axis=(1, 2))
    assert np.all(changed >= 1) and changed.mean() < 3  # every neighbour differs, in few entries
    with pytest.raises(ConfigurationError, match="integers"):
        discrete.rollout(9, np.full((6, 1), 0.5))


def test_multidiscrete_and_refused_spaces():
    multi = toy(ToyMulti)
    t = multi.sample_trajectories(1, 30, np.random.default_rng(0))
    assert t.controls.shape == (30, 6, 2) and t.controls[..., 1].max() <= 1 and t.controls[..., 0].max() == 2
    assert multi.optimal_trajectory(1, multi.random_weights(np.random.default_rng(0))).controls.shape == (6, 2)
    with pytest.raises(ConfigurationError, match=r"Dict\(.*push"):
        toy(DictActions)


def test_a_nondeterministic_environment_is_refused():
    with pytest.raises(ConfigurationError, match="not deterministic.*reset\\(seed="):
        toy(Noisy)


def test_bad_options_and_controls_raise_clear_errors(box):
    with pytest.raises(ConfigurationError, match="features"):
        GymnasiumDomain(env=ToyBox, features="no_colon_here", horizon=10)
    with pytest.raises(ConfigurationError, match="nosuchmodule"):
        GymnasiumDomain(env=ToyBox, features="nosuchmodule:f", horizon=10)
    with pytest.raises(ConfigurationError, match="env"):
        GymnasiumDomain(env=ToyBox(), features=toy_features, horizon=10)  # an instance, not a factory
    with pytest.raises(ConfigurationError, match="NoSuchEnv"):
        GymnasiumDomain(env="NoSuchEnv-v0", features=toy_features, horizon=10)
    with pytest.raises(ConfigurationError, match="horizon"):
        GymnasiumDomain(env=ToyBox, features=toy_features)  # no spec, no max_episode_steps
    with pytest.raises(ConfigurationError, match="weights"):
        GymnasiumDomain(env=ToyBox, features=toy_features, horizon=10, weights=[1, 2])
    with pytest.raises(ShapeError, match="shape"):
        GymnasiumDomain(env=ToyBox, features=lambda o, a: np.ones((2, 2)), horizon=10)
    with pytest.raises(ConfigurationError, match="state"):
        box.sample_trajectories(-1, 5, np.random.default_rng(0))
    with pytest.raises(ConfigurationError, match="\\[-1, 1\\]"):
        box.rollout(1, np.full((6, 1), 1.5))
    with pytest.raises(ShapeError, match="controls"):
        box.rollout(1, np.zeros((5, 1)))


def test_early_termination_gives_short_rollouts_and_features_of_any_length(box):
    phi, obs, act = box.rollout(3, np.ones((6, 1)))  # full force right: leaves |x| < 4? not in 60 steps
    assert len(obs) == len(act) + 1 <= 61
    fast = GymnasiumDomain(env=ToyBox, features=toy_features, horizon=600, segments=2, pool_size=4, cem_iterations=0)
    _, obs, act = fast.rollout(3, np.ones((2, 1)))
    assert len(act) < 600 and abs(obs[-1, 0]) > 4  # terminated when it left the track


def test_replays_are_deterministic_and_a_pickled_copy_agrees(box):
    g = np.random.default_rng(5)
    u = box.controls.random(8, box.segments, g)
    a = box.trajectories(11, u)
    b = pickle.loads(pickle.dumps(box)).trajectories(11, u)
    np.testing.assert_array_equal(a.phi, b.phi)
    np.testing.assert_array_equal(a.phi, box.trajectories(11, u).phi)


@pytest.mark.parametrize("cls", [ToyBox, ToyDiscrete])
def test_cem_beats_the_best_of_many_random_rollouts(cls):
    """The optimiser (at the defaults) against the best and worst of 2000 random rollouts: at least
    as good, and timed (printed; far fewer rollouts than the random search)."""
    d = GymnasiumDomain(env=cls, features=toy_features, horizon=60, segments=6)
    g = np.random.default_rng(7)
    for _ in range(2):
        state, w = d.random_state(g), d.random_weights(g)
        t0 = time.perf_counter()
        r = d.sample_trajectories(state, 2000, g).phi @ w
        t_random = time.perf_counter() - t0
        before = d.stats["rollouts"]
        t0 = time.perf_counter()
        best = d.optimal_trajectory(state, w)
        t_cem = time.perf_counter() - t0
        worst = d.least_optimal_trajectory(state, w)
        spent = d.stats["rollouts"] - before
        print(
            f"{cls.__name__}: CEM {best.reward(w):.5f} in {t_cem:.2f} s vs best of 2000 random {r.max():.5f} "
            f"in {t_random:.2f} s; both optimisers {spent} rollouts"
        )
        assert best.reward(w) >= r.max() - 1e-12
        assert worst.reward(w) <= r.min() + 1e-12
        assert spent < 2000
        np.testing.assert_array_equal(best.phi, d.optimal_trajectory(state, w, np.random.default_rng(99)).phi)


def test_render_draws_frames_or_observations_with_the_reward(box, discrete):
    import matplotlib.pyplot as plt

    for d, has_frames in ((box, True), (discrete, False)):
        t = d.sample_trajectories(2, 2, np.random.default_rng(0))[0]
        frames = d.frames(t)
        assert (frames is not None) == has_frames
        if has_frames:
            assert len(frames) == len(d.observations(t)) and frames[0].shape == (24, 48, 3)
        fig = d.render(t, w=d.random_weights(np.random.default_rng(0)))
        assert "reward" in fig.axes[0].get_title()
        assert (len(fig.axes[0].images) == 1) == has_frames
        plt.close(fig)


def test_make_domain_by_name_and_the_module_env_id_form():
    d = make_domain("gymnasium", env=f"{HERE}:InquireToyBox-v0", features=f"{HERE}:toy_features", **SMALL)
    assert d.horizon == 60 and d.segments == 3 and d.dim == 4  # the registered max_episode_steps; ceil(60 / 25)
    assert d.random_weights(np.random.default_rng(0)).shape == (4,)


def test_a_horizon_beyond_the_time_limit_is_kept():
    d = make_domain(
        "gymnasium",
        env=f"{HERE}:InquireToyDiscrete-v0",
        features=f"{HERE}:toy_features",
        horizon=90,
        segments=3,
        **SMALL,
    )  # registered with max_episode_steps=60
    _, obs, act = d.rollout(0, np.ones((3, 1)))  # no push: the point never leaves the track
    assert len(act) == 90 and len(obs) == 91


def test_the_cli_runs_a_gymnasium_domain(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [
            "run",
            "--domain",
            "gymnasium",
            "--domain-option",
            f"env={HERE}:InquireToyDiscrete-v0",
            "--domain-option",
            f"features={HERE}:toy_features",
            "--domain-option",
            "pool_size=10",
            "-N",
            "10",
            "-M",
            "6",
            "--queries",
            "2",
            "--runs",
            "1",
            "--tests",
            "2",
            "--agent",
            "inquire",
            "--agent",
            "corrections-only",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    config = json.loads((out / "config.json").read_text())
    assert config["domain"] == "gymnasium" and config["domain_options"]["env"] == f"{HERE}:InquireToyDiscrete-v0"
    assert "AUC on gymnasium" in capsys.readouterr().out
    rows = (out / "records.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 3  # two agents, K + 1 records each


def test_two_workers_give_the_serial_records(tmp_path):
    from inquire_opt.running.campaign import run_campaign
    from inquire_opt.running.config import CampaignConfig, Condition

    config = CampaignConfig(
        conditions=(Condition("gymnasium"), Condition("gymnasium", True)),
        agents=("inquire", "demo-only", "binary-only"),
        base={"n_trajectories": 12, "n_weights": 6, "n_queries": 3, "runs": 2, "n_test_states": 2},
        domain_options={
            "gymnasium": {"env": f"{HERE}:InquireToyBox-v0", "features": f"{HERE}:toy_features", "segments": 4, **SMALL}
        },
    )
    serial = run_campaign(config, tmp_path / "serial", backend="serial")
    parallel = run_campaign(config, tmp_path / "parallel", backend="local", workers=2)
    assert serial.status == parallel.status == "finished"
    assert len(serial.records) == 2 * 3 * 2 * 4
    assert parallel.records == serial.records
