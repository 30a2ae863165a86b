"""The question page of the study app: a pending query with its kind's widget, what the robot
believes and its best trajectory so far.

:func:`query_page` renders it (the real questions and the practice one); the widget's context
comes from :func:`widget_context`: the query's trajectories as pictures for a widget that picks
among them, or the domain's editor (and alternatives to pick among) for one that makes a
trajectory (:func:`editor_context`).  :func:`fingerprint` names what a page shows, so the page's
script (and a test) can tell a new query from a reload of the same one.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from inquire_opt.core.types import Query, Trajectory
from inquire_opt.teach.pages import templates
from inquire_opt.teach.session import Pending, SessionRunner, StudyShared
from inquire_opt.teach.views import View
from inquire_opt.teach.widgets import widget_of

if TYPE_CHECKING:
    from inquire_opt.teach.app import TeachApp

__all__ = ["query_page", "widget_context", "editor_context", "fingerprint"]

#: a trajectory's picture address (its animation, for views that show one), or None to draw it inline
Media = Callable[[Trajectory], str]


def fingerprint(query: Query) -> str:
    """A short hash of what a query shows (its type and trajectories' features)."""
    h = hashlib.sha256(query.interaction.encode() + np.ascontiguousarray(query.trajectories.phi).tobytes())
    return h.hexdigest()[:16]


def query_page(
    teach: TeachApp,
    runner: SessionRunner,
    shared: StudyShared,
    view: View,
    pending: Pending,
    *,
    show_belief: bool = True,
    is_practice: bool = False,
) -> str:
    """The page of ``pending`` (query ``pending.k`` of ``runner``'s session, or its practice question)."""
    token, q = runner.token, pending.query
    kind, widget = q.kind, widget_of(q.kind)

    def media(traj: Trajectory) -> str:
        return teach.media_url(token, traj)

    shown = _shown_trajectories(q, widget.needs_editor)
    scale = view.scale(shown + [pending.best]) if shown else None
    context = widget_context(teach, token, shared, view, pending, media, shown, scale)
    return templates.get_template("query").render(
        title=view.title,
        practice=is_practice,
        k=pending.k,
        total=runner.k_total,
        remaining=runner.k_total - pending.k,
        name=kind.name,
        prompt=kind.prompt or f"Answer this {kind.label or kind.name}.",
        widget_html=templates.from_string(widget.template).render(**context),
        widget_script=templates.from_string(widget.script).render(**context) if widget.script else "",
        editor=context["editor"],
        start=context["start"],
        fingerprint=fingerprint(q),
        show_belief=show_belief,
        bars=_belief_bars(view, pending),
        best=view.picture(pending.best, media, scale=scale),
        base=f"{teach.prefix}/s/{token}",
    )


def _shown_trajectories(query: Query, needs_editor: bool) -> list[Trajectory]:
    """The trajectories a page shows as pictures: none for a demonstration over the whole
    sample set (the page shows the state and the editor), else the query's."""
    shows_all = query.samples is not None and len(query.trajectories) == len(query.samples) and needs_editor
    return [] if shows_all else [query.trajectories[i] for i in range(len(query.trajectories))]


def widget_context(
    teach: TeachApp,
    token: str,
    shared: StudyShared,
    view: View,
    pending: Pending,
    media: Media,
    shown: list[Trajectory],
    scale: Any,
) -> dict[str, Any]:
    """What the query's widget template and script are rendered with: the pictures of ``shown``
    (lettered A, B, ...), the kind's choice labels or the editor's context."""
    kind = pending.query.kind
    context: dict[str, Any] = {
        "pictures": [view.picture(t, media, scale=scale) for t in shown],
        "letters": [_letter(i) for i in range(max(len(shown), 1))],
        "interaction": kind,
        "prompt": kind.prompt,
        "labels": [],
        "editor": None,
        "alternatives": [],
        "start": None,
        "preview": "",
        "summary": "",
        "state_picture": "",
    }
    if widget_of(kind).needs_editor:
        context.update(editor_context(teach, token, shared, view, pending, media, scale))
    else:
        context["labels"] = kind.choice_labels(pending.query)
    return context


def editor_context(
    teach: TeachApp, token: str, shared: StudyShared, view: View, pending: Pending, media: Media, scale: Any
) -> dict[str, Any]:
    """The editor widget's context: the domain's editor starting from the shown trajectory
    (a type that ``edits_shown``) or from rest, and alternatives to pick among."""
    q = pending.query
    edits_shown = bool(getattr(q.kind, "edits_shown", False))
    editor = view.editor_spec(q.state)
    out: dict[str, Any] = {
        "editor": editor,
        "alternatives": [],
        "start": None,
        "preview": "",
        "summary": "",
        "state_picture": "" if edits_shown else view.state_picture(q.state, media),
    }
    if editor is None or (edits_shown and editor["kind"] != "point"):
        alts = teach.alternatives(token, shared, view, q, pending.k)
        out["alternatives"] = [
            {"picture": view.picture(alts[i], media, scale=scale), "controls": json.dumps(view.controls_of(alts[i]))}
            for i in range(len(alts))
        ]
    if editor is not None:
        out["start"] = _editor_start(view, q, editor, edits_shown)
        out["preview"] = _editor_preview(view, q, editor, out["start"], media, scale)
    return out


def _editor_start(view: View, query: Query, editor: dict[str, Any], edits_shown: bool) -> Any:
    """Where the editor starts: the shown trajectory's controls (a correction), every control at
    0 (a demonstration with the curve editor), or None (the pizza's topping is not placed yet)."""
    if edits_shown:
        return view.controls_of(query.trajectories[0])
    if editor["kind"] != "point":
        return np.zeros((editor["segments"], len(editor["channels"]))).tolist()
    return None


def _editor_preview(view: View, query: Query, editor: dict[str, Any], start: Any, media: Media, scale: Any) -> str:
    """The picture of the editor's start: the interactive pizza, or the trajectory of the start's controls."""
    if editor["kind"] == "point":
        return view.editable_picture(query.state, start)
    return view.picture(view.make(query.state, start), media, scale=scale)


def _belief_bars(view: View, pending: Pending) -> str:
    """What the robot believes (the estimate's weights as bars)."""
    from inquire_opt.teach.draw import bars_svg

    return bars_svg(pending.belief.mean, view.feature_names)


def _letter(i: int) -> str:
    return chr(65 + i) if i < 26 else str(i + 1)
