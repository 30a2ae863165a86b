"""What a participant reads when the researcher writes nothing of their own: the consent, the
instructions (the task's goal in plain words, from the domain's view) with one worked example,
and the app's icon."""

from __future__ import annotations

import threading
from html import escape

import numpy as np

from inquire_opt.running.seeds import SeedKey, rng_for
from inquire_opt.teach.views import View

__all__ = ["DEFAULT_CONSENT", "default_instructions", "instruction_example", "EXAMPLE_STREAM", "FAVICON"]

#: the seed-tree key of the instructions' example (every key: :class:`~inquire_opt.running.seeds.SeedKey`)
EXAMPLE_STREAM = SeedKey.EXAMPLE
#: trajectories the example is picked from
EXAMPLE_SAMPLES = 16
_example_lock = threading.Lock()

#: the app's icon (a robot's head), so no page asks for a missing /favicon.ico
FAVICON = (
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16"><rect x="2" y="4" width="12" height="10" '
    b'rx="2" fill="#234"/><circle cx="6" cy="9" r="1.5" fill="#fff"/><circle cx="10" cy="9" r="1.5" '
    b'fill="#fff"/><rect x="7" y="1" width="2" height="3" fill="#234"/></svg>'
)

#: what the study asks of the participant when the researcher gives no consent text of their own
DEFAULT_CONSENT = (
    "This study records your answers and how long each one takes; it records no name and nothing "
    "else about you. You can stop at any time by closing this page, and you may skip any question."
)


def default_instructions(view: View, total: int) -> str:
    """The default instructions: the task's goal in plain words (the view's) and how to answer."""
    return (
        f"{view.goal}\n\nYou will answer {total} questions. Each shows one or more ways the robot could do the "
        "task and asks you about them: which is better, whether one is good, or to show or improve one. "
        "Answer by what you think does the task best; there are no wrong answers. If you cannot answer a "
        "question, skip it."
    )


def _has_goal(view: View) -> bool:
    """Whether the domain's reference weights are the goal its view states (the built-in physical
    domains; a gymnasium domain only with its ``weights`` option)."""
    from inquire_opt.teach.views import CurvesView, LanderView, PizzaView

    return isinstance(view, (CurvesView, LanderView, PizzaView)) or getattr(view.domain, "_weights", None) is not None


def _cell(view: View, key: str, title: str, traj, media, scale=None) -> str:
    head = f"<b>{title}</b><br>" if title else ""
    return (
        f'<div class="option" id="example-{key}">{head}{view.picture(traj, media, scale=scale)}<br>'
        f'<span class="hint">{escape(view.describe(traj))}</span></div>'
    )


def instruction_example(view: View, seed: int, media) -> str:
    """The instructions' example (HTML): how to read a picture, then one of three forms.

    - The view's ``example_optimal`` (its domain's optimiser takes a second or so, and its
      optimum under the reference weights does what the goal says: the linear system, the
      pizza): a good way (the optimum) and a poor way (the worst of :data:`EXAMPLE_SAMPLES`
      samples) from one start, and what good answers about them are;
    - another domain whose reference weights are the stated goal (the lander: its optimiser takes
      20 s, and the best random flights crash): the poor way alone, and why "no" is the answer;
    - a domain without a stated goal: one sample, to show how a picture reads.

    Drawn once per view and seed from ``rng_for(seed, EXAMPLE_STREAM)``, outside every learning run."""
    cache = view.__dict__.setdefault("_examples", {})
    with _example_lock:
        if seed not in cache:
            rng = rng_for(seed, EXAMPLE_STREAM)
            with view.lock:
                domain = view.domain
                state = domain.random_state(rng) if domain.has_state else None
                samples = domain.sample_trajectories(state, EXAMPLE_SAMPLES, rng)
                w = domain.random_weights(rng)
                order = np.argsort(samples.phi @ w)
                good = domain.optimal_trajectory(state, w, rng) if getattr(view, "example_optimal", False) else None
            cache[seed] = (good, samples[int(order[0])], samples[int(order[-1])])
        good, poor, sample = cache[seed]
    read = f'<p id="how-to-read">{escape(view.how_to_read)}</p>'
    if not _has_goal(view):
        return read + f'<div class="options">{_cell(view, "sample", "", sample, media)}</div>'
    if good is None:
        return (
            read + f'<div class="options">{_cell(view, "poor", "A poor way", poor, media)}</div>'
            '<p id="good-answer">Asked whether this is a good way, a good answer is no: it does not do what '
            "the task asks. Asked to improve it, change it until it does.</p>"
        )
    scale = view.scale([good, poor])
    cells = _cell(view, "good", "A: a good way", good, media, scale) + _cell(
        view, "poor", "B: a poor way", poor, media, scale
    )
    return (
        read + f'<div class="options">{cells}</div><p id="good-answer">Asked which of these two does the task '
        "better, a good answer is A. Asked whether B is a good way, a good answer is no. Asked to improve B, "
        "change it until it looks more like A.</p>"
    )
