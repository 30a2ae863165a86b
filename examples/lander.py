"""LunarLanderContinuous-v3 through the adapter, with the built-in ``lander`` domain's four
features written as a user would: the observations are (x, y, vx, vy, angle, angular velocity,
leg contacts); an episode that ends early holds its last observation to the 450 frames.

    inquire-opt run --domain gymnasium --domain-option env=LunarLanderContinuous-v3 \\
        --domain-option features=examples.lander:features --domain-option horizon=450 \\
        --domain-option segments=10 --domain-option weights=[0.55,0.55,0.41,0.48]
"""

import numpy as np

HORIZON = 450
feature_names = ["upright", "slow", "near the pad", "ends on the pad"]
OPTIONS = {
    "env": "LunarLanderContinuous-v3",
    "features": "examples.lander:features",
    "horizon": HORIZON,
    "segments": 10,
    "weights": [0.55, 0.55, 0.41, 0.48],
}


def features(observations, actions):
    obs = np.asarray(observations, dtype=float)[1:]
    held = HORIZON - len(obs)  # frames after the episode ended hold its last observation

    def mean(x):
        return (np.sum(x) + held * x[-1]) / HORIZON

    return np.exp(
        -np.array(
            [
                mean(np.abs(obs[:, 4])),
                mean(np.linalg.norm(obs[:, 2:4], axis=1)),
                mean(np.linalg.norm(obs[:, 0:2], axis=1)),
                np.linalg.norm(obs[-1, 0:2]),
            ]
        )
    )


features.feature_names = feature_names
