"""The views of the built-in domains whose trajectories a person makes with an editor.

- the curve editor (:class:`CurvesView`, the linear system; :class:`LanderView`, the lunar
  lander's two engines): a few handles per control, dragged or moved by the keys, interpolated
  over the S parts (:func:`curve_controls`) and re-simulated with the domain's own
  ``trajectories``; the linear system is drawn as state and control curves (SVG), the lander as
  an animation of gymnasium's rendered frames;
- the point editor (:class:`PizzaView`): the pizza from above; the person clicks or drags the topping.

:func:`inquire_opt.teach.views.make_view` picks them; each is importable from
:mod:`inquire_opt.teach.views`.
"""

from __future__ import annotations

import base64
from collections import OrderedDict
from typing import TYPE_CHECKING

import numpy as np

from inquire_opt.core.types import Trajectory
from inquire_opt.teach.answers import AnswerError
from inquire_opt.teach.draw import curves_svg, lander_animation, pizza_svg
from inquire_opt.teach.view_base import View, _key, controls_array

if TYPE_CHECKING:
    from inquire_opt.domains.lander import LunarLanderDomain

__all__ = ["CurvesView", "LanderView", "PizzaView", "curve_controls", "KNOTS"]

#: handles per control in the curve editor (fewer when there are fewer parts)
KNOTS = 6


def curve_controls(base, knots, low: float = -1.0, high: float = 1.0) -> np.ndarray:
    """The controls (S, k) the curve editor sends (its page script computes the same): the start
    ``base`` (S, k) plus, per control, the offsets of the K handles ``knots`` (K, k) from the start
    at the handles' places ``j (S - 1) / (K - 1)`` (in parts), interpolated linearly between the
    handles (hat functions), clipped to [low, high] and rounded to 3 decimals.  From a start of
    0 this is the linear interpolation of the handles' values."""
    base, knots = np.asarray(base, dtype=float), np.asarray(knots, dtype=float)
    s, n_k = base.shape[0], knots.shape[0]
    gap = (s - 1) / (n_k - 1) if n_k > 1 else 1.0
    pos = np.arange(n_k) * gap
    parts = np.arange(s)
    at = np.stack([[np.interp(p, parts, base[:, c]) for c in range(base.shape[1])] for p in pos])  # (K, k)
    hat = np.ones((s, 1)) if n_k == 1 else np.maximum(0.0, 1.0 - np.abs(parts[:, None] - pos[None]) / gap)  # (S, K)
    return np.round(np.clip(base + hat @ (knots - at), low, high), 3)


class _Sliders(View):
    """The curve editor: the domain's S parts by the view's ``channels``, each control in [-1, 1],
    re-simulated with the domain's own ``trajectories``."""

    editor = "curve"
    channels: tuple[str, ...] = ()
    #: one sentence on what the controls do, above the curve editor
    help = ""

    def editor_spec(self, state):
        from inquire_opt.teach.draw import COLORS

        return {
            "kind": "curve",
            "segments": int(self.domain.n_segments),
            "channels": list(self.channels),
            "low": -1.0,
            "high": 1.0,
            "step": 0.05,
            "knots": min(KNOTS, int(self.domain.n_segments)),
            "colors": list(COLORS),
            "help": self.help,
        }

    def make(self, state, controls):
        shape = (self.domain.n_segments, len(self.channels))
        u = controls_array(controls, shape)
        if not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1.0):
            raise AnswerError(422, "controls must be numbers in [-1, 1]")
        with self.lock:
            return self.domain.trajectories(state, u[None])[0]


class CurvesView(_Sliders):
    title = "bring four quantities to zero"
    goal = (
        "The robot controls four quantities, x1 to x4. Each starts somewhere above zero, and the goal is to "
        "bring all four to zero and keep them there. It can push on each quantity (pushes p1 to p4), but "
        "pushing costs effort: a good way reaches the goal without pushing harder than needed."
    )
    how_to_read = (
        "Top: the four quantities over time, one colour each; the dashed line is the goal, zero. "
        "Bottom: how hard the robot pushes on each quantity over time, in the same colours "
        "(from -1, full push down, to +1, full push up)."
    )
    help = "How hard the robot pushes on each quantity over time (-1: full push down, +1: full push up)."
    example_optimal = True
    channels = ("push p1 on x1", "push p2 on x2", "push p3 on x3", "push p4 on x4")

    def __init__(self, domain):
        super().__init__(domain)
        self.feature_names = [f"x{i + 1} near 0" for i in range(4)] + [f"little push p{i + 1}" for i in range(4)]

    def _states(self, traj):
        if traj.states is not None:
            return traj.states
        with self.lock:
            return self.domain.simulate(np.asarray(traj.state, dtype=float), np.asarray(traj.controls)[None])[1][0]

    def scale(self, trajectories):
        xs = np.concatenate([self._states(t) for t in trajectories])
        return min(0.0, float(xs.min())), max(0.0, float(xs.max()))

    def picture(self, traj, media, *, scale=None):
        return curves_svg(self._states(traj), traj.controls, self.domain.hold, scale=scale or self.scale([traj]))

    def state_picture(self, state, media):
        x = np.asarray(state, dtype=float)
        return (
            "x1 to x4 start at " + ", ".join(f"{v:.1f}" for v in x[:-1]) + f" and {x[-1]:.1f}; "
            "the goal is to bring them to 0"
        )

    def describe(self, traj):
        xs = self._states(traj)
        return (
            f"ends {np.linalg.norm(xs[-1]):.1f} from the goal (it started {np.linalg.norm(xs[0]):.1f} away); "
            f"pushes at {100 * np.mean(np.abs(traj.controls)):.0f}% of full strength on average"
        )


#: the lander's outcomes in plain words
_OUTCOMES = {
    "crashed": "crashed",
    "left": "flew off the screen",
    "rested": "landed and came to rest",
    "timeout": "was still flying when the time ran out",
}


class LanderView(_Sliders):
    title = "land the lunar lander"
    goal = (
        "The robot flies a lunar lander. It should come down gently and upright, and land on the pad "
        "between the two flags."
    )
    how_to_read = (
        "Each picture is a short film of one flight (it plays on its own and repeats): the lander "
        "starts at the top, the pad is between the two yellow flags."
    )
    help = (
        "The engines over time: main engine (below 0 off, 0 to +1 from half to full thrust) and side engines "
        "(below -0.5 push left, above +0.5 push right, in between off)."
    )
    channels = ("main engine", "side engines")
    #: the lander (or a checking wrapper, which calls through to it)
    domain: LunarLanderDomain

    def __init__(self, domain):
        super().__init__(domain)
        self.feature_names = ["upright", "slow", "near the pad", "ends on the pad"]
        self._env = None
        self._cache: OrderedDict = OrderedDict()

    def animation(self, state, controls) -> tuple[bytes, str]:
        key = _key(state, controls)
        with self.lock:
            if key not in self._cache:
                if self._env is None:
                    self._env = self.domain._make_env("rgb_array")
                self._cache[key] = lander_animation(self.domain, self._env, state, controls)
                if len(self._cache) > 64:
                    self._cache.popitem(last=False)
            return self._cache[key]

    def picture(self, traj, media, *, scale=None):
        if media is None:  # inline (previews)
            data, outcome = self.animation(traj.state, traj.controls)
            src = "data:image/webp;base64," + base64.b64encode(data).decode()
        else:
            src = media(traj)
        return f'<img class="lander" width="300" height="200" alt="lander episode" src="{src}">'

    def state_picture(self, state, media):
        zero = Trajectory(phi=np.ones(4), state=state, controls=np.zeros((self.domain.n_segments, 2)))
        return "the lander falling with its engines off, from this start:<br>" + self.picture(zero, media)

    def describe(self, traj):
        with self.lock:
            phi, obs, outcome = self.domain.rollout(traj.state, np.asarray(traj.controls))
        seconds = (len(obs) - 1) / 50.0  # gymnasium's lander runs at 50 frames per second
        where = np.linalg.norm(obs[-1, :2])
        near = "on the pad" if where < 0.2 else "near the pad" if where < 0.5 else "far from the pad"
        return f"the lander {_OUTCOMES.get(outcome, outcome)} after {seconds:.1f} s, {near}"


class PizzaView(View):
    title = "place the next topping"
    goal = (
        "The robot puts the next topping on a pizza. A good place is on the left half of the pizza, about "
        "4 cm from the nearest topping (about the width of two toppings)."
    )
    how_to_read = (
        "The pizza seen from above: red circles are the toppings already on it, the green one is "
        "where the new topping goes; the dashed ring marks 4 cm around the nearest topping."
    )
    editor = "point"
    example_optimal = True

    def __init__(self, domain):
        super().__init__(domain)
        self.feature_names = ["right (x)", "up (y)", "gap to nearest", "off 4 cm spacing"]

    def _svg(self, state, point, element_id=None):
        d = self.domain
        return pizza_svg(state.toppings, point, d.radius, d.topping_radius, d.spacing, element_id=element_id)

    def picture(self, traj, media, *, scale=None):
        return self._svg(traj.state, traj.controls)

    def state_picture(self, state, media):
        return self._svg(state, None)

    def editable_picture(self, state, point):
        """The pizza the person places the topping on (``point``: where it starts, or None)."""
        return self._svg(state, point, element_id="pizza-edit")

    def editor_spec(self, state):
        return {"kind": "point", "reach": self.domain.reach, "radius": self.domain.radius}

    def make(self, state, controls):
        try:
            p = np.array(controls, dtype=float)
        except (TypeError, ValueError):
            raise AnswerError(422, "a topping position is [x, y] in cm") from None
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise AnswerError(422, "a topping position is [x, y] in cm")
        if np.linalg.norm(p) > self.domain.reach + 1e-9:
            raise AnswerError(422, f"the topping must lie on the pizza (within {self.domain.reach:g} cm of the centre)")
        with self.lock:
            return self.domain.trajectories(state, p[None])[0]

    def describe(self, traj):
        d = float(traj.phi[2] * self.domain.radius)
        side = "left" if traj.controls[0] < 0 else "right"
        return f"the new topping is on the {side} half, {d:.1f} cm from the nearest one"
