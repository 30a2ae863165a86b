"""How a domain with rendered frames (the gymnasium adapter) is shown to a person: :class:`FramesView`."""

from __future__ import annotations

import base64
from collections import OrderedDict
from typing import Any

import numpy as np

from inquire_opt.core.types import Trajectory
from inquire_opt.errors import InquireError
from inquire_opt.running.seeds import SeedKey, rng_for
from inquire_opt.teach.answers import AnswerError
from inquire_opt.teach.draw import bars_svg, crop_box, frames_animation, series_svg
from inquire_opt.teach.views import KNOTS, View, _key, controls_array

__all__ = ["FramesView", "CROP_STREAM"]

#: the seed key of the crop box's rollouts, under the root seed 0 (whatever the study's seed):
#: ``(7, 0xC0)``.  7 is the value of :attr:`SeedKey.CANDIDATE_STATES`, taken for this stream
#: before the keys had names; it is not a run's candidate states (their keys have four parts,
#: ``(7, task, run, k)``, so the streams differ).  It stays: the crop box, hence every picture
#: of a study, depends on it.
CROP_STREAM = (SeedKey.CANDIDATE_STATES, 0xC0)


class FramesView(View):
    """A domain with ``frames(trajectory)`` (rendered images or None) and ``observations(trajectory)``:
    an animation of the frames (served by the app's media route), else the observations over
    time; the features as bars beneath; sliders when the domain has ``control_editor()``."""

    #: frames in one animation at most (every k-th step is shown beyond that)
    max_frames = 60
    width = 240

    how_to_read = "Each picture is a short film of one episode (it plays on its own and repeats), its features below."
    #: the app renders these animations in this view, not in worker processes: the crop box comes
    #: from the first state this instance shows, so a worker's copy would crop differently
    animations_in_workers = False

    def __init__(self, domain):
        super().__init__(domain)
        self.feature_names = list(getattr(domain, "feature_names", self.feature_names))
        self._editor = domain.control_editor() if callable(getattr(domain, "control_editor", None)) else None
        if self._editor and self._editor.get("kind") == "sliders" and float(self._editor.get("step", 1)) < 1:
            from inquire_opt.teach.draw import COLORS  # continuous controls: the curve editor

            self._editor = {
                **self._editor,
                "kind": "curve",
                "colors": list(COLORS),
                "knots": min(KNOTS, int(self._editor["segments"])),
                "help": f"The controls over the episode (from {self._editor['low']:g} to {self._editor['high']:g}).",
            }
        self.editor = self._editor["kind"] if self._editor else None
        env = str(getattr(domain, "env_id", "") or getattr(domain, "name", ""))
        self.title = env.rsplit(":", 1)[-1].split("-v")[0].replace("_", " ") if env else ""
        self.goal = str(
            getattr(domain, "goal", "")
            or f"The robot acts in {self.title or 'an environment'}. Teach it what a good episode is: the "
            "bars under each film say how it scores on "
            + ", ".join(self.feature_names)
            + "."
        )
        if not self.shows_films:
            self.how_to_read = "Each picture shows one episode: its observations over time, its features below."
        self._cache: OrderedDict = OrderedDict()
        self._box: tuple[int, int, int, int] | None = None

    @property
    def shows_films(self) -> bool:
        """Whether the pictures are films (the domain renders frames), else observations over time."""
        return bool(getattr(self.domain, "renders_frames", True))

    def _traj(self, state, controls) -> Trajectory:
        return Trajectory(phi=np.zeros(self.domain.dim), state=state, controls=np.asarray(controls, dtype=float))

    def animation(self, state, controls) -> tuple[bytes, str]:
        key = _key(state, controls)
        with self.lock:
            if key not in self._cache:
                every = max(1, -(-int(getattr(self.domain, "horizon", self.max_frames)) // self.max_frames))
                domain: Any = self.domain  # a domain with frames (the gymnasium adapter)
                frames = domain.frames(self._traj(state, controls), every=every)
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
        background (drawn with :data:`CROP_STREAM`); the whole frame when that is nearly all of it."""
        if self._box is None:
            rng = rng_for(0, *CROP_STREAM)
            domain: Any = self.domain
            with self.lock:
                sample = domain.sample_trajectories(state, 4, rng)
                seen = [f for i in range(len(sample)) for f in domain.frames(sample[i], every=every)]
            h, w = frames[0].shape[:2]
            box = crop_box(seen + list(frames)) or (0, h, 0, w)
            self._box = box if (box[1] - box[0]) * (box[3] - box[2]) < 0.8 * h * w else (0, h, 0, w)
        return self._box

    def _bars(self, traj) -> str:
        phi = np.asarray(traj.phi, dtype=float)
        return bars_svg(phi / max(1.0, float(np.max(np.abs(phi)))), self.feature_names, width=self.width + 60)

    def picture(self, traj, media, *, scale=None):
        if self.shows_films:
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
            return "a new episode"
        zero = np.full((self._editor["segments"], len(self._editor["channels"])), float(self._editor["low"]))
        if self._editor["low"] < 0 < self._editor["high"]:
            zero[:] = 0.0
        with self.lock:
            traj = self.domain.trajectories(state, zero[None])[0]
        return f"the episode with every control at {zero.flat[0]:g}:<br>" + self.picture(traj, media)

    def describe(self, traj):
        with self.lock:
            _, obs, act = self.domain.rollout(traj.state, np.asarray(traj.controls))
        fps = float(getattr(self.domain, "render_fps", 30) or 30)
        horizon = int(getattr(self.domain, "horizon", len(act)))
        feats = ", ".join(f"{n} {v:.2f}" for n, v in zip(self.feature_names, traj.phi))
        ended = "ends early, " if len(act) < horizon else ""
        return f"{ended}lasts {len(act) / fps:.1f} s; {feats}"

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
