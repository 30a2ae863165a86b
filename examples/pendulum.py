"""Pendulum-v1 (Box actions, torque in [-2, 2]): swing up and hold, gently.

Observations are (cos theta, sin theta, angular velocity), theta = 0 upright.

    inquire-opt run --domain gymnasium --domain-option env=Pendulum-v1 \\
        --domain-option features=examples.pendulum:features
"""

import numpy as np

feature_names = ["upright", "ends upright", "calm", "small torque"]
OPTIONS = {"env": "Pendulum-v1", "features": "examples.pendulum:features", "horizon": 100, "segments": 5}


def features(observations, actions):
    cos, speed = observations[1:, 0], observations[1:, 2]
    return np.array(
        [
            np.mean((1 + cos) / 2),  # upright on average, in [0, 1]
            (1 + observations[-1, 0]) / 2,  # upright at the end
            np.mean(np.exp(-np.abs(speed) / 2)),  # slow swinging
            np.mean(np.exp(-np.abs(actions[:, 0]))),  # little torque
        ]
    )


features.feature_names = feature_names
