"""CartPole-v1 (Discrete actions: push left 0 or right 1): keep the pole up, near the centre.

Observations are (cart position, cart velocity, pole angle, pole angular velocity); the
episode ends when the pole tips beyond 12 degrees or the cart leaves [-2.4, 2.4].

    inquire-opt run --domain gymnasium --domain-option env=CartPole-v1 \\
        --domain-option features=examples.cartpole:features --domain-option horizon=100
"""

import numpy as np

HORIZON = 100
feature_names = ["survives", "centred", "pole upright", "pushes right"]
OPTIONS = {"env": "CartPole-v1", "features": "examples.cartpole:features", "horizon": HORIZON, "segments": 20}


def features(observations, actions):
    x, angle = observations[1:, 0], observations[1:, 2]
    return np.array(
        [
            len(actions) / HORIZON,  # fraction of the horizon before the pole falls
            np.mean(np.exp(-np.abs(x))),  # cart near the centre
            np.mean(np.exp(-np.abs(angle) / 0.1)),  # pole near vertical
            np.mean(actions),  # share of pushes to the right
        ]
    )


features.feature_names = feature_names
