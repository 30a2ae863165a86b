"""The interface of a view (:class:`View`): how one domain's trajectories are shown to a person,
built from what the person sets, and which alternatives the person may pick among.

The views themselves are :mod:`inquire_opt.teach.views` (any domain, and the choice of a domain's
view), :mod:`inquire_opt.teach.editor_views` (the built-in domains a person edits) and
:mod:`inquire_opt.teach.frames_view` (rendered frames); each is importable from
:mod:`inquire_opt.teach.views`.
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Callable
from html import escape
from typing import Any

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Query, Trajectory, TrajectorySet
from inquire_opt.errors import InquireError
from inquire_opt.running.seeds import SeedKey, rng_for
from inquire_opt.teach.answers import AnswerError
from inquire_opt.teach.draw import bars_svg

__all__ = ["View", "Media", "controls_array", "N_ALTERNATIVES", "ALTERNATIVES_STREAM"]

#: nearby alternatives offered with a correction
N_ALTERNATIVES = 4
#: the seed-tree key of the alternatives a person picks among, ``(ALTERNATIVES_STREAM, run, k)``
#: under the study's seed (every key: :class:`~inquire_opt.running.seeds.SeedKey`)
ALTERNATIVES_STREAM = SeedKey.ALTERNATIVES
#: a trajectory's picture address for a page (``None`` in its place: the picture inline)
Media = Callable[[Trajectory], str]


def _key(state: Any, controls: Any) -> str:
    """A short hash of a trajectory's start and controls (the key of its cached animation)."""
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

    editor: str | None = None  # "curve", "sliders", "point", or None (pick among alternatives)
    #: what the robot does, a few words for the page's title (empty: none)
    title = ""
    #: the task's goal in plain words, for the participant's instructions
    goal = "The robot is learning what a good way to do its task is, and you are its teacher."
    #: how to read one picture of a trajectory (the instructions' example)
    how_to_read = "Each picture shows one way the robot could do the task."
    #: whether the instructions' good example is the domain's optimum (its optimiser takes a second or so)
    example_optimal = False

    def __init__(self, domain: Domain) -> None:
        self.domain = domain
        self.lock = threading.RLock()
        self.feature_names = [f"feature {i + 1}" for i in range(domain.dim)]

    # pictures
    def picture(self, traj: Trajectory, media: Media | None, *, scale: Any = None) -> str:
        return bars_svg(np.tanh(traj.phi), self.feature_names)

    def state_picture(self, state: Any, media: Media | None) -> str:
        return f"<pre>{escape(repr(state))[:400]}</pre>"

    def scale(self, trajectories: list[Trajectory]) -> Any:
        return None

    def describe(self, traj: Trajectory) -> str:
        return "features " + ", ".join(f"{n} {v:.3f}" for n, v in zip(self.feature_names, traj.phi))

    # editing
    def editor_spec(self, state: Any) -> dict[str, Any] | None:
        return None

    def editable_picture(self, state: Any, point: Any) -> str:
        """The picture a point editor (``editor_spec`` of kind ``"point"``) places on; only a view
        with that editor has one."""
        raise NotImplementedError(f"{type(self).__name__} has no point editor")

    def controls_of(self, traj: Trajectory) -> Any:
        return None if traj.controls is None else np.asarray(traj.controls, dtype=float).round(6).tolist()

    def make(self, state: Any, controls: Any) -> Trajectory:
        raise AnswerError(422, f"{self.domain.name} trajectories cannot be set by hand; pick an alternative")

    def alternatives(self, query: Query, k: int, seed: int, run: int) -> TrajectorySet:
        """Alternatives a person may pick as a correction or demonstration (deterministic per query)."""
        rng = rng_for(seed, ALTERNATIVES_STREAM, run, k)
        base = query.trajectories[0]
        if getattr(query.kind, "edits_shown", False):  # a correction: variations of the shown trajectory
            try:
                with self.lock:
                    return self.domain.neighbours(base, N_ALTERNATIVES, rng, scale=0.15)
            except InquireError:
                pass
        pool = query.samples if query.samples is not None else query.trajectories
        return pool.take(rng.choice(len(pool), size=min(N_ALTERNATIVES * 2, len(pool)), replace=False))
