"""Your own environment in 20 lines: a point on a line that should reach x = 1, gently."""

import gymnasium as gym
import numpy as np


class Reach(gym.Env):
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)  # seeds self.np_random: every start is a pure function of the seed
        self.x, self.v = self.np_random.uniform(-1.0, 0.0), 0.0
        return np.array([self.x, self.v], np.float32), {}

    def step(self, action):
        self.v = 0.9 * self.v + 0.1 * float(action[0])
        self.x += self.v
        return np.array([self.x, self.v], np.float32), 0.0, False, False, {}


if "Reach-v0" not in gym.registry:
    gym.register("Reach-v0", entry_point=Reach, max_episode_steps=50)


def features(observations, actions):
    x = observations[1:, 0]
    return np.array([np.exp(-abs(x[-1] - 1)), np.mean(np.exp(-np.abs(x - 1))), np.mean(np.exp(-np.abs(actions)))])
