"""MountainCarContinuous-v0 (Box actions, force in [-1, 1]): climb the right hill, cheaply.

Observations are (position in [-1.2, 0.6], velocity in [-0.07, 0.07]); the goal is at 0.45.

    inquire-opt run --domain gymnasium --domain-option env=MountainCarContinuous-v0 \\
        --domain-option features=examples.mountain_car:features
"""

import numpy as np

feature_names = ["far right", "ends near the goal", "fast", "small force"]
OPTIONS = {
    "env": "MountainCarContinuous-v0",
    "features": "examples.mountain_car:features",
    "horizon": 300,
    "segments": 6,
}


def features(observations, actions):
    position, velocity = observations[1:, 0], observations[1:, 1]
    return np.array(
        [
            np.mean((position + 1.2) / 1.8),  # how far right on average, in [0, 1]
            np.exp(-abs(observations[-1, 0] - 0.45) / 0.5),  # final distance to the goal
            np.mean(np.abs(velocity)) / 0.07,  # speed, in [0, 1]
            np.mean(np.exp(-np.abs(actions[:, 0]))),  # little force
        ]
    )


features.feature_names = feature_names
