"""How a domain's trajectories are shown to a person and built from what the person sets.

A view (:class:`View`, :mod:`inquire_opt.teach.view_base`) wraps one domain instance (and a
lock: the app's request threads share it); :func:`make_view` picks a domain's:

- the built-in domains a person edits (:mod:`inquire_opt.teach.editor_views`):
  :class:`CurvesView` (linear system: state and control curves, the curve editor),
  :class:`LanderView` (an animation of gymnasium's rendered frames, the curve editor for its two
  engines) and :class:`PizzaView` (the pizza from above; the person clicks or drags the topping);
- :class:`ProfileView` (parameter estimation): the eight scores as bars;
- a domain that offers ``frames(trajectory)`` and ``observations(trajectory)`` (the gymnasium
  adapter, :class:`FramesView`, :mod:`inquire_opt.teach.frames_view`): an animation of its
  rendered frames, or its observations over time when it renders none, beside its features as
  bars; ``control_editor()``, when it has one, gives the curve editor (continuous controls) or
  the sliders (discrete ones);
- any other domain (:class:`FeatureView`): its trajectories by ``Domain.render`` when it has one
  (else their features as bars), and the person corrects or demonstrates by picking among
  alternatives (``Domain.neighbours`` of the shown trajectory, else samples of T).

Every view also says, for the participant's instructions, what the task is (``title`` and
``goal``, plain words, no internal names) and how to read its pictures (``how_to_read``).
Every name above is importable from this module.
"""

from __future__ import annotations

import base64
import io
from typing import Any

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.teach.draw import bars_svg
from inquire_opt.teach.editor_views import KNOTS, CurvesView, LanderView, PizzaView, curve_controls
from inquire_opt.teach.view_base import N_ALTERNATIVES, View, controls_array
from inquire_opt.teach.view_base import _key as _key  # teach.frames_view imports it from here

__all__ = [
    "View",
    "CurvesView",
    "LanderView",
    "PizzaView",
    "FeatureView",
    "ProfileView",
    "make_view",
    "curve_controls",
    "controls_array",
    "N_ALTERNATIVES",
    "KNOTS",
]  # and FramesView (teach.frames_view), by __getattr__


class FeatureView(View):
    """Any domain: ``Domain.render`` (as a PNG) when it draws, else the features as bars.
    A domain's own ``goal`` and ``title`` attributes (plain words), when it has them, are the
    participant's."""

    def __init__(self, domain):
        super().__init__(domain)
        self.goal = str(getattr(domain, "goal", "") or self.goal)
        self.title = str(getattr(domain, "title", "") or self.title)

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


class ProfileView(FeatureView):
    """Parameter estimation: a trajectory is eight numbers, shown as bars."""

    title = "profiles of eight scores"
    goal = (
        "Each option is a profile of eight scores, drawn as bars (green: above zero, red: below). There is "
        "no right answer: the robot is learning which profiles you like better, that is, how much each of "
        "the eight scores matters to you. Decide by your own taste, and stay consistent."
    )
    how_to_read = "One profile: its eight scores as bars, from -1 (long red bar) through 0 to +1 (long green bar)."

    def __init__(self, domain):
        super().__init__(domain)
        self.feature_names = [f"score {i + 1}" for i in range(domain.dim)]

    def picture(self, traj, media, *, scale=None):  # the scores are a unit vector's entries, in [-1, 1]
        return bars_svg(np.asarray(traj.phi, dtype=float), self.feature_names, width=260)

    def describe(self, traj):
        return "scores " + ", ".join(f"{v:+.2f}" for v in np.asarray(traj.phi, dtype=float))


def make_view(domain: Domain) -> View:
    """The view of ``domain``: an editor for the built-in domains, alternatives for others."""
    from inquire_opt.domains.lander import LunarLanderDomain
    from inquire_opt.domains.lds import LinearDynamicalSystem
    from inquire_opt.domains.parameter_estimation import ParameterEstimation
    from inquire_opt.domains.pizza import PizzaArrangement

    seen: Any = domain  # a wrapper (a checking GuardedDomain) is shown as the domain it wraps, and calls through it
    while isinstance(getattr(type(seen), "inner", None), property):
        seen = seen.inner
    for cls, view in (
        (LinearDynamicalSystem, CurvesView),
        (LunarLanderDomain, LanderView),
        (PizzaArrangement, PizzaView),
        (ParameterEstimation, ProfileView),
    ):
        if type(seen) is cls:
            return view(domain)
    if callable(getattr(domain, "frames", None)) and callable(getattr(domain, "observations", None)):
        from inquire_opt.teach.frames_view import FramesView

        return FramesView(domain)
    return FeatureView(domain)


def __getattr__(name: str):
    """``FramesView`` lives in :mod:`inquire_opt.teach.frames_view` (imported when asked for)."""
    if name == "FramesView":
        from inquire_opt.teach.frames_view import FramesView

        return FramesView
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
