"""How a domain's trajectories are shown to a person and built from what the person sets.

A :class:`View` wraps one domain instance (and a lock: the app's request threads share
it).  The three built-in domains have editors:

- :class:`CurvesView` (linear system): state and control curves (SVG); the controls are
  S x 4 sliders in [-1, 1], re-simulated with the domain's own ``trajectories``;
- :class:`LanderView`: an animation of gymnasium's rendered frames; S x 2 sliders;
- :class:`PizzaView`: the pizza from above; the person clicks or drags the topping.

A domain that offers ``frames(trajectory)`` and ``observations(trajectory)`` (the gymnasium
adapter, :class:`FramesView`) is shown as an animation of its rendered frames, or its observations
over time when it renders none, beside its features as bars; ``control_editor()``, when it has
one, gives the sliders.  Any other domain (:class:`FeatureView`) shows its trajectories by ``Domain.render`` when it
has one (else their features as bars), and the person corrects or demonstrates by picking
among alternatives (``Domain.neighbours`` of the shown trajectory, else samples of T).
"""

from __future__ import annotations

import base64
import hashlib
import io
import threading
from collections import OrderedDict
from html import escape
from typing import Any

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Query, Trajectory, TrajectorySet
from inquire_opt.errors import InquireError
from inquire_opt.running.seeds import rng_for
from inquire_opt.teach.answers import AnswerError
from inquire_opt.teach.draw import (bars_svg, crop_box, curves_svg, frames_animation, lander_animation, pizza_svg,
                                    series_svg)

__all__ = ["View", "CurvesView", "LanderView", "PizzaView", "FeatureView", "FramesView", "make_view", "N_ALTERNATIVES"]

#: nearby alternatives offered with a correction
N_ALTERNATIVES = 4


def _key(state: Any, controls: Any) -> str:
    h = hashlib.sha256(repr(state).encode() + np.ascontiguousarray(controls, dtype=float).tobytes())
    return h.hexdigest()[:20]


def controls_array(controls: Any, shape: tuple[int, int]) -> np.ndarray:
    """A person's controls as a float array of ``shape`` (segments, channels), or a 422."""
    try:
        u = np.array(controls, dtype=float)
    except (TypeError, ValueError):
        raise AnswerError(422, f"controls must be a {shape[0]} x {shape[1]} array of numbers") from None
    if u.shape != shape:
        raise AnswerError(422, f"controls must have shape {shape[0]} x {shape[1]}, got {'x'.join(map(str, u.shape))}")
    return u


class View:
    """Shows trajectories (``picture``) and builds a trajectory from a person's controls (``make``)."""

    editor: str | None = None  # "sliders", "point", or None (pick among alternatives)
    #: the task's goal in plain words, for the participant's instructions
    goal = "The robot is learning what a good way to do its task is, and you are its teacher."

    def __init__(self, domain: Domain) -> None:
        self.domain = domain
        self.lock = threading.RLock()
        self.feature_names = [f"feature {i + 1}" for i in range(domain.dim)]

    # pictures
    def picture(self, traj: Trajectory, media, *, scale=None) -> str:
        return bars_svg(np.tanh(traj.phi), self.feature_names)

    def state_picture(self, state: Any, media) -> str:
        return f"<pre>{escape(repr(state))[:400]}</pre>"

    def scale(self, trajectories: list[Trajectory]):
        return None

    def describe(self, traj: Trajectory) -> str:
        return "features " + ", ".join(f"{n} {v:.3f}" for n, v in zip(self.feature_names, traj.phi))

    # editing
    def editor_spec(self, state: Any) -> dict | None:
        return None

    def controls_of(self, traj: Trajectory) -> Any:
        return None if traj.controls is None else np.asarray(traj.controls, dtype=float).round(6).tolist()

    def make(self, state: Any, controls: Any) -> Trajectory:
        raise AnswerError(422, f"{self.domain.name} trajectories cannot be set by hand; pick an alternative")

    def alternatives(self, query: Query, k: int, seed: int, run: int) -> TrajectorySet:
        """Alternatives a person may pick as a correction or demonstration (deterministic per query)."""
        rng = rng_for(seed, 7, run, k)
        base = query.trajectories[0]
        if getattr(query.kind, "edits_shown", False):  # a correction: variations of the shown trajectory
            try:
                with self.lock:
                    return self.domain.neighbours(base, N_ALTERNATIVES, rng, scale=0.15)
            except InquireError:
                pass
        pool = query.samples if query.samples is not None else query.trajectories
        return pool.take(rng.choice(len(pool), size=min(N_ALTERNATIVES * 2, len(pool)), replace=False))


class FeatureView(View):
    """Any domain: ``Domain.render`` (as a PNG) when it draws, else the features as bars."""

    def picture(self, traj, media, *, scale=None):
        try:
            with self.lock:
                import matplotlib

                matplotlib.use("Agg")
                import matplotlib.pyplot as plt

                fig = self.domain.render(traj)
                buf = io.BytesIO()
                fig.savefig(buf, format="png", dpi=70)
                plt.close(fig)
            return f'<img alt="trajectory" src="data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}">'
        except NotImplementedError:
            return super().picture(traj, media)


class _Sliders(View):
    editor = "sliders"
    channels: tuple[str, ...] = ()

    def editor_spec(self, state):
        return {"kind": "sliders", "segments": int(self.domain.n_segments), "channels": list(self.channels),
                "low": -1.0, "high": 1.0, "step": 0.05}

    def make(self, state, controls):
        shape = (self.domain.n_segments, len(self.channels))
        u = controls_array(controls, shape)
        if not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1.0):
            raise AnswerError(422, "controls must be numbers in [-1, 1]")
        with self.lock:
            return self.domain.trajectories(state, u[None])[0]


class CurvesView(_Sliders):
    goal = ("The robot steers a system of four quantities toward zero, its goal, and it should not spend more "
            "effort than it must. Teach it how much each of these matters to you.")
    channels = ("u1", "u2", "u3", "u4")

    def __init__(self, domain):
        super().__init__(domain)
        self.feature_names = [f"x{i + 1} near goal" for i in range(4)] + [f"u{i + 1} small" for i in range(4)]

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
        return "start state x0 = (" + ", ".join(f"{v:.2f}" for v in np.asarray(state)) + "); goal (0, 0, 0, 0)"

    def describe(self, traj):
        xs = self._states(traj)
        return (f"final distance to goal {np.linalg.norm(xs[-1]):.2f} (start {np.linalg.norm(xs[0]):.2f}), "
                f"mean |control| {np.mean(np.abs(traj.controls)):.2f}")


class LanderView(_Sliders):
    goal = "The robot flies a lunar lander. It should come down gently and upright on the pad between the two flags."
    channels = ("main engine", "side engines")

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
        return f"{outcome} after {seconds:.1f} s, {np.linalg.norm(obs[-1, :2]):.2f} from the pad"


class PizzaView(View):
    goal = "The robot puts the next topping on a pizza. Teach it where a new topping looks best to you."
    editor = "point"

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
        return f"topping at ({traj.controls[0]:.1f}, {traj.controls[1]:.1f}) cm, {d:.1f} cm from the nearest"


class FramesView(View):
    """A domain with ``frames(trajectory)`` (rendered images or None) and ``observations(trajectory)``:
    an animation of the frames (served by the app's media route), else the observations over
    time; the features as bars beneath; sliders when the domain has ``control_editor()``."""

    #: frames in one animation at most (every k-th step is shown beyond that)
    max_frames = 60
    width = 240

    def __init__(self, domain):
        super().__init__(domain)
        self.feature_names = list(getattr(domain, "feature_names", self.feature_names))
        self._editor = domain.control_editor() if callable(getattr(domain, "control_editor", None)) else None
        self.editor = "sliders" if self._editor else None
        self._cache: OrderedDict = OrderedDict()
        self._box: tuple[int, int, int, int] | None = None

    def _traj(self, state, controls) -> Trajectory:
        return Trajectory(phi=np.zeros(self.domain.dim), state=state, controls=np.asarray(controls, dtype=float))

    def animation(self, state, controls) -> tuple[bytes, str]:
        key = _key(state, controls)
        with self.lock:
            if key not in self._cache:
                every = max(1, -(-int(getattr(self.domain, "horizon", self.max_frames)) // self.max_frames))
                frames = self.domain.frames(self._traj(state, controls), every=every)
                if not frames:
                    raise AnswerError(404, f"{self.domain.name} renders no frames")
                fps = float(getattr(self.domain, "render_fps", 30) or 30)
                r0, r1, c0, c1 = self._crop(state, every, frames)
                frames = [f[r0:r1, c0:c1] for f in frames]
                self._cache[key] = (frames_animation(frames, fps=fps, every=every, size=(self.width, 0)), "")
                if len(self._cache) > 64:
                    self._cache.popitem(last=False)
            return self._cache[key]

    def _crop(self, state, every: int, frames: list) -> tuple[int, int, int, int]:
        """One crop box for every picture of the study (pictures that are compared share a scale):
        where the frames of a few random rollouts from the first state shown ever differ from the
        background (with ``rng_for(0, 7, 0xC0)``); the whole frame when that is nearly all of it."""
        if self._box is None:
            rng = rng_for(0, 7, 0xC0)
            with self.lock:
                sample = self.domain.sample_trajectories(state, 4, rng)
                seen = [f for i in range(len(sample)) for f in self.domain.frames(sample[i], every=every)]
            h, w = frames[0].shape[:2]
            box = crop_box(seen + list(frames)) or (0, h, 0, w)
            self._box = box if (box[1] - box[0]) * (box[3] - box[2]) < 0.8 * h * w else (0, h, 0, w)
        return self._box

    def _bars(self, traj) -> str:
        phi = np.asarray(traj.phi, dtype=float)
        return bars_svg(phi / max(1.0, float(np.max(np.abs(phi)))), self.feature_names, width=self.width + 60)

    def picture(self, traj, media, *, scale=None):
        if getattr(self.domain, "renders_frames", True):
            if media is None:  # inline (previews)
                data, _ = self.animation(traj.state, traj.controls)
                src = "data:image/webp;base64," + base64.b64encode(data).decode()
            else:
                src = media(traj)
            shown = f'<img class="frames" width="{self.width}" alt="episode" src="{src}">'
        else:
            with self.lock:
                shown = series_svg(self.domain.observations(traj), width=self.width + 60)
        return f'<div class="episode">{shown}<br>{self._bars(traj)}</div>'

    def state_picture(self, state, media):
        if self._editor is None:
            return f"reset seed {state}"
        zero = np.full((self._editor["segments"], len(self._editor["channels"])), float(self._editor["low"]))
        if self._editor["low"] < 0 < self._editor["high"]:
            zero[:] = 0.0
        with self.lock:
            traj = self.domain.trajectories(state, zero[None])[0]
        return f"reset seed {state} (controls at {zero.flat[0]:g} shown):<br>" + self.picture(traj, media)

    def describe(self, traj):
        with self.lock:
            _, obs, act = self.domain.rollout(traj.state, np.asarray(traj.controls))
        feats = ", ".join(f"{n} {v:.2f}" for n, v in zip(self.feature_names, traj.phi))
        return f"{len(act)} of {getattr(self.domain, 'horizon', len(act))} steps; {feats}"

    def editor_spec(self, state):
        return dict(self._editor) if self._editor else None

    def make(self, state, controls):
        if not self._editor:
            return super().make(state, controls)
        shape = (self._editor["segments"], len(self._editor["channels"]))
        u = controls_array(controls, shape)
        try:
            with self.lock:
                return self.domain.trajectories(state, u[None])[0]
        except InquireError as exc:
            raise AnswerError(422, str(exc)) from None


def make_view(domain: Domain) -> View:
    """The view of ``domain``: an editor for the built-in domains, alternatives for others."""
    from inquire_opt.domains.lander import LunarLanderDomain
    from inquire_opt.domains.lds import LinearDynamicalSystem
    from inquire_opt.domains.pizza import PizzaArrangement

    for cls, view in ((LinearDynamicalSystem, CurvesView), (LunarLanderDomain, LanderView), (PizzaArrangement, PizzaView)):
        if type(domain) is cls:
            return view(domain)
    if callable(getattr(domain, "frames", None)) and callable(getattr(domain, "observations", None)):
        return FramesView(domain)
    return FeatureView(domain)
