"""Pizza arrangement (Appendix B.1, domain 4): where to put the next topping.

A state is a :class:`PizzaState`, the centres (k, 2) of the toppings already
on a pizza of radius ``radius`` cm (default 15); a "trajectory" is the (x, y)
in cm of the next topping, which must lie in the disc of radius
``radius - topping_radius`` (so it fits on the pizza).  With ``d`` the
distance to the nearest existing topping, the paper's four features are,
in units of the pizza radius R (so all four are bounded and share one unit):

    phi = [x / R, y / R, d / R, |d - spacing| / R]          (spacing = 4 cm)

The reference ground truth ``[-5, 0, 0, -80]`` normalised rewards the left
half and 4 cm gaps.  Samples are uniform in the disc.

Optimal placement (``optimal_trajectory``) is a Lipschitz branch and bound
over squares covering the disc, exact up to ``tol`` in reward: on a square
with centre c and half-sides (h, h) every feasible p satisfies
``phi(p).w <= a.c + (|a1| + |a2|) h + (|w3| + |w4|) sqrt(2) h`` with
``a = w[:2] / R`` (linear part exact, ``d`` is 1-Lipschitz), squares whose
bound is below the best feasible value found are discarded, the rest split
in four, until no square's bound exceeds the best value by more than
``tol``.  The returned value is then within ``tol`` of the global maximum.
If the live squares exceed ``max_boxes`` (a weight vector with a large
near-optimal set), the search stops, the remaining gap is counted in
``stats`` and logged (``on_failure="raise"`` raises :class:`SolverError`).

Distance (corrections): Euclidean distance between placements, in units of R.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Trajectory, TrajectorySet, unit_rows
from inquire_opt.errors import ConfigurationError, ShapeError, SolverError

__all__ = ["PizzaArrangement", "PizzaState"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class PizzaState:
    """Centres (k, 2), in cm, of the toppings already placed (k >= 1)."""

    toppings: np.ndarray

    def __post_init__(self) -> None:
        t = np.array(self.toppings, dtype=float, ndmin=2)
        if t.ndim != 2 or t.shape[1] != 2 or t.shape[0] < 1:
            raise ShapeError(f"pizza toppings must be (k >= 1, 2) centres, got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ConfigurationError("pizza toppings must be finite")
        t.setflags(write=False)
        object.__setattr__(self, "toppings", t)


class PizzaArrangement(Domain):
    name = "pizza"
    #: the options' ranges (inquire_opt.core.options): sizes bounded before any work starts
    option_ranges: ClassVar[dict] = {
        "radius": (1e-3, 1e4),
        "topping_radius": (1e-4, 1e4),
        "spacing": (1e-4, 1e4),
        "min_toppings": (1, 1000),
        "max_toppings": (1, 1000),
        "tol": (1e-15, 1.0),
        "max_boxes": (100, 10**8),
        "on_failure": ("fallback", "raise"),
    }
    has_state = True

    def __init__(
        self,
        radius: float = 15.0,
        topping_radius: float = 1.5,
        spacing: float = 4.0,
        min_toppings: int = 1,
        max_toppings: int = 8,
        tol: float = 1e-6,
        max_boxes: int = 400_000,
        on_failure: str = "fallback",
    ) -> None:
        if not (0 < topping_radius < radius and spacing > 0 and tol > 0):
            raise ConfigurationError(
                f"pizza needs 0 < topping_radius < radius, spacing > 0, tol > 0; got {radius=}, {topping_radius=}, {spacing=}, {tol=}"
            )
        if not (1 <= min_toppings <= max_toppings) or max_boxes < 100:
            raise ConfigurationError(
                f"pizza needs 1 <= min_toppings <= max_toppings and max_boxes >= 100, got "
                f"{min_toppings=}, {max_toppings=}, {max_boxes=}"
            )
        if on_failure not in ("fallback", "raise"):
            raise ConfigurationError(f"pizza option on_failure must be 'fallback' or 'raise', got {on_failure!r}")
        self.radius, self.topping_radius, self.spacing = float(radius), float(topping_radius), float(spacing)
        self.reach = self.radius - self.topping_radius  # feasible centres: |p| <= reach
        self.min_toppings, self.max_toppings = int(min_toppings), int(max_toppings)
        self.tol, self.max_boxes, self.on_failure = float(tol), int(max_boxes), on_failure
        self.dim = 4
        self.stats: Counter = Counter()

    # ----------------------------------------------------------------- states
    def random_state(self, rng: np.random.Generator) -> PizzaState:
        k = int(rng.integers(self.min_toppings, self.max_toppings + 1))
        return PizzaState(self._uniform_disc(k, rng))

    state_description = "toppings already placed"

    def describe_state(self, state) -> float:
        return float(len(self.check_state(state)))

    def check_state(self, state) -> np.ndarray:
        if not isinstance(state, PizzaState):
            raise ConfigurationError(f"a pizza state is a PizzaState, got {type(state).__name__}")
        if np.any(np.linalg.norm(state.toppings, axis=1) > self.reach + 1e-9):
            raise ConfigurationError(f"a topping of the pizza state lies off the pizza (|centre| > {self.reach} cm)")
        return state.toppings

    def random_weights(self, rng: np.random.Generator) -> np.ndarray:
        """The reference ground truth ``[-5, 0, 0, -80]`` normalised (fixed)."""
        return unit_rows(np.array([[-5.0, 0.0, 0.0, -80.0]]))[0]

    # --------------------------------------------------------------- features
    def _uniform_disc(self, n: int, rng: np.random.Generator) -> np.ndarray:
        r = self.reach * np.sqrt(rng.uniform(0.0, 1.0, n))
        a = rng.uniform(0.0, 2 * np.pi, n)
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)

    def features(self, toppings: np.ndarray, points: np.ndarray) -> np.ndarray:
        """phi (N, 4) of placements ``points`` (N, 2) next to ``toppings`` (k, 2)."""
        d = np.sqrt(np.min(np.sum((points[:, None, :] - toppings[None]) ** 2, axis=2), axis=1))
        big_r = self.radius
        return np.column_stack(
            [points[:, 0] / big_r, points[:, 1] / big_r, d / big_r, np.abs(d - self.spacing) / big_r]
        )

    def trajectories(self, state, points: np.ndarray) -> TrajectorySet:
        toppings = self.check_state(state)
        points = np.array(points, dtype=float, ndmin=2)
        if points.shape[1:] != (2,):
            raise ShapeError(f"pizza placements must be (N, 2), got {points.shape}")
        if np.any(np.linalg.norm(points, axis=1) > self.reach + 1e-9):
            raise ConfigurationError(f"a placement lies off the pizza (|p| > {self.reach} cm)")
        return TrajectorySet(phi=self.features(toppings, points), state=state, controls=points)

    def neighbours(self, trajectory, n, rng, *, scale=0.1):
        """Placements moved by ``N(0, (scale * 2 reach)^2)`` per axis, pulled back onto the pizza."""
        p = np.asarray(trajectory.controls, dtype=float).reshape(1, 2)
        moved = p + 2.0 * self.reach * scale * rng.standard_normal((int(n), 2))
        norms = np.linalg.norm(moved, axis=1, keepdims=True)
        moved = np.where(norms > self.reach, moved * (self.reach / np.maximum(norms, 1e-12)), moved)
        return self.trajectories(trajectory.state, moved)

    def sample_trajectories(self, state, n: int, rng: np.random.Generator) -> TrajectorySet:
        self.check_sample_count(n)
        toppings = self.check_state(state)
        points = self._uniform_disc(int(n), rng)
        return TrajectorySet(phi=self.features(toppings, points), state=state, controls=points)

    # ------------------------------------------------------------ optimiser
    def _maximise(self, state, w: np.ndarray) -> Trajectory:
        toppings = self.check_state(state)
        w = self.check_weights(w)
        a = w[:2] / self.radius
        lip_d = (abs(w[2]) + abs(w[3])) / self.radius
        reach = self.reach

        def value(p):
            return self.features(toppings, p) @ w

        def project(c):  # nearest feasible point
            n = np.linalg.norm(c, axis=1, keepdims=True)
            return np.where(n > reach, c * (reach / np.maximum(n, 1e-300)), c)

        # seed the incumbent with the toppings' spacing rings and a grid
        g = np.linspace(-reach, reach, 65)
        grid = np.array(np.meshgrid(g, g)).reshape(2, -1).T
        ang = np.linspace(0, 2 * np.pi, 256, endpoint=False)
        ring = (toppings[:, None, :] + self.spacing * np.stack([np.cos(ang), np.sin(ang)], 1)[None]).reshape(-1, 2)
        seeds = project(np.concatenate([grid, ring, toppings, reach * np.stack([np.cos(ang), np.sin(ang)], 1)]))
        sv = value(seeds)
        i = int(np.argmax(sv))
        best_p, best_v = seeds[i], float(sv[i])

        h = reach / 8
        c1 = (np.arange(8) * 2 + 1) * h - reach
        centres = np.array(np.meshgrid(c1, c1)).reshape(2, -1).T
        gap = np.inf
        for _ in range(80):
            # drop squares that miss the disc
            centres = centres[np.linalg.norm(centres, axis=1) <= reach + np.sqrt(2) * h]
            if centres.size == 0:  # every live square lay off the disc
                gap = 0.0
                break
            feas = project(centres)
            v = value(feas)
            j = int(np.argmax(v))
            if v[j] > best_v:
                best_p, best_v = feas[j], float(v[j])
            # phi.w is defined on the whole plane, so its value at a centre off the disc bounds too
            upper = value(centres) + (abs(a[0]) + abs(a[1])) * h + lip_d * np.sqrt(2) * h
            gap = float(max(np.max(upper) - best_v, 0.0))
            centres = centres[upper > best_v + self.tol]
            if centres.size == 0:
                gap = min(gap, self.tol)
                break
            if 4 * len(centres) > self.max_boxes:
                break
            h /= 2
            offs = np.array([[-h, -h], [-h, h], [h, -h], [h, h]])
            centres = (centres[:, None, :] + offs[None]).reshape(-1, 2)
        self.stats["optimizer_calls"] += 1
        if gap > self.tol:
            msg = f"pizza: branch and bound stopped with gap {gap:.3g} > tol {self.tol:g} ({len(centres)} live squares)"
            if self.on_failure == "raise":
                raise SolverError(msg + "; raise max_boxes or tol")
            self.stats["optimizer_gap_exceeded"] += 1
            log.warning(msg)
        return Trajectory(phi=self.features(toppings, best_p[None])[0], state=state, controls=best_p)

    def optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The placement maximising ``phi . w`` within ``tol`` (branch and bound)."""
        return self._maximise(state, self.check_weights(w))

    def least_optimal_trajectory(self, state, w, rng=None) -> Trajectory:
        """The placement minimising ``phi . w`` within ``tol``."""
        return self._maximise(state, -self.check_weights(w))

    def distance(self, trajectories: TrajectorySet, reference: Trajectory) -> np.ndarray:
        return (
            np.linalg.norm(np.asarray(trajectories.controls) - np.asarray(reference.controls)[None], axis=1)
            / self.radius
        )

    # ---------------------------------------------------------------- people
    def render(self, trajectory: Trajectory, *, w=None, ax=None):
        """The pizza from above: existing toppings, the new one (red) and its 4 cm ring."""
        import matplotlib.pyplot as plt
        from matplotlib.patches import Circle

        fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(4, 4))
        toppings = self.check_state(trajectory.state)
        p = np.asarray(trajectory.controls, dtype=float)
        ax.add_patch(Circle((0, 0), self.radius, color="#e8c07d"))
        for c in toppings:
            ax.add_patch(Circle(tuple(c), self.topping_radius, color="#a33"))
        ax.add_patch(Circle(tuple(p), self.topping_radius, color="#d22", ec="k", lw=1.5))
        nearest = toppings[int(np.argmin(np.linalg.norm(toppings - p, axis=1)))]
        ax.add_patch(Circle(tuple(nearest), self.spacing, fill=False, ls="--", ec="k", lw=0.8))
        ax.axvline(0, color="k", lw=0.5, alpha=0.4)
        ax.set_xlim(-self.radius * 1.05, self.radius * 1.05)
        ax.set_ylim(-self.radius * 1.05, self.radius * 1.05)
        ax.set_aspect("equal")
        title = f"next topping at ({p[0]:.1f}, {p[1]:.1f}) cm"
        if w is not None:
            title += f"\nreward phi.w = {trajectory.reward(self.check_weights(w)):.4f}"
        ax.set_title(title, fontsize=9)
        return fig

    def __repr__(self) -> str:
        return f"PizzaArrangement(radius={self.radius}, spacing={self.spacing})"
