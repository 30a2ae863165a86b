"""Parameter estimation (Appendix B.1, domain 1): estimate a random unit vector directly.

There is no state; a "trajectory" is a unit vector drawn uniformly from the
sphere in R^d and its features are the vector itself, so the reward of a
trajectory is its cosine to the ground truth.  Demonstrations are not offered:
the optimal trajectory *is* the ground truth, so one demonstration would hand
it over.  The distance between trajectories (for corrections) is the
Euclidean distance between the vectors.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from inquire_opt._validate import positive_int
from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Trajectory, TrajectorySet, unit_rows

__all__ = ["ParameterEstimation"]


class ParameterEstimation(Domain):
    name = "parameter-estimation"
    #: the optimal trajectory is w* itself, so a demonstration would hand over the answer
    #: (the paper disables demonstrations here)
    excluded_interactions = ("demonstration",)
    has_state = False
    #: the options' ranges (inquire_opt.core.options)
    option_ranges: ClassVar[dict] = {"dim": (2, 10_000)}

    def __init__(self, dim: int = 8) -> None:
        self.dim = positive_int("parameter-estimation dim", dim, 2)

    def random_state(self, rng: np.random.Generator) -> None:
        return None

    def random_weights(self, rng: np.random.Generator) -> np.ndarray:
        return unit_rows(rng.standard_normal((1, self.dim)))[0]

    def sample_trajectories(self, state, n: int, rng: np.random.Generator) -> TrajectorySet:
        self.check_sample_count(n)
        return TrajectorySet(phi=unit_rows(rng.standard_normal((int(n), self.dim))), state=None)

    def _check_w(self, w) -> np.ndarray:
        return unit_rows(self.check_weights(w)[None])[0]

    def optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        return Trajectory(phi=self._check_w(w))

    def least_optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        return Trajectory(phi=-self._check_w(w))

    def distance(self, trajectories: TrajectorySet, reference: Trajectory) -> np.ndarray:
        return np.linalg.norm(trajectories.phi - reference.phi, axis=1)

    def render(self, trajectory: Trajectory, *, w=None, ax=None):
        """Bar chart of the trajectory's vector, beside ``w`` when given."""
        import matplotlib.pyplot as plt

        fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(5, 3))
        x = np.arange(self.dim)
        width = 0.4 if w is not None else 0.8
        ax.bar(x - (width / 2 if w is not None else 0), trajectory.phi, width, label="trajectory")
        if w is not None:
            w = self._check_w(w)
            ax.bar(x + width / 2, w, width, label="w")
            ax.set_title(f"reward phi.w = {float(trajectory.phi @ w):.3f}")
        ax.set_xticks(x)
        ax.set_xlabel("feature")
        ax.legend()
        return fig

    def __repr__(self) -> str:
        return f"ParameterEstimation(dim={self.dim})"
