"""The participant's routes of the study app (``/s/TOKEN/...``): the question page, its status,
consent, answers, previews and pictures.  A link's token reaches its own session only: an
unknown token is a 404 whatever the route."""

from __future__ import annotations

import hashlib
import json
from typing import TYPE_CHECKING, Any

import numpy as np
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.routing import Route

from inquire_opt.teach.answers import AnswerError, learner_answer, parse_body
from inquire_opt.teach.bodies import json_body
from inquire_opt.teach.pages import templates
from inquire_opt.teach.practice import PracticeQuestions
from inquire_opt.teach.session import Pending, SessionRunner, StudyShared
from inquire_opt.teach.texts import default_instructions, instruction_example
from inquire_opt.teach.views import View
from inquire_opt.teach.widgets import widget_of

if TYPE_CHECKING:
    from inquire_opt.teach.app import TeachApp

__all__ = ["participant_routes", "fingerprint"]


def fingerprint(query) -> str:
    """A short hash of what a query shows (its type and trajectories' features)."""
    h = hashlib.sha256(query.interaction.encode() + np.ascontiguousarray(query.trajectories.phi).tobytes())
    return h.hexdigest()[:16]


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def participant_routes(teach: TeachApp) -> list[Route]:
    """The routes under ``/s/{token}``; links are built on ``teach.public`` and ``teach.prefix``."""
    store, public, prefix = teach.store, teach.public, teach.prefix
    practice = PracticeQuestions(store)  # the practice question before query 1 (never learned from)

    def session_of(request: Request) -> tuple[SessionRunner, StudyShared, View]:
        runner = teach.runner(request.path_params["token"])
        if runner is None:
            raise AnswerError(404, "no such session")
        shared, view = teach.study(runner.session.study)
        return runner, shared, view

    def query_page(
        runner: SessionRunner,
        shared: StudyShared,
        view: View,
        pending: Pending,
        *,
        show_belief: bool = True,
        is_practice: bool = False,
    ) -> str:
        token, q = runner.token, pending.query
        kind, widget = q.kind, widget_of(q.kind)
        media = lambda traj: teach.media_url(token, traj)  # noqa: E731
        shows_all = q.samples is not None and len(q.trajectories) == len(q.samples) and widget.needs_editor
        shown = (
            [] if shows_all else [q.trajectories[i] for i in range(len(q.trajectories))]
        )  # a demonstration: the state
        scale = view.scale(shown + [pending.best]) if shown else None
        pictures = [view.picture(t, media, scale=scale) for t in shown]
        context: dict[str, Any] = {
            "pictures": pictures,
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
        if widget.needs_editor:
            context.update(_editor_context(teach, token, shared, view, pending, media, scale))
        else:
            context["labels"] = kind.choice_labels(q)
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
            bars=_bars(view, pending),
            best=view.picture(pending.best, media, scale=scale),
            base=f"{prefix}/s/{token}",
        )

    def session_page(request: Request) -> Response:
        try:
            runner, shared, view = session_of(request)
        except AnswerError as exc:
            return HTMLResponse(f"<h1>{exc.message}</h1>", status_code=exc.status)
        texts = store.texts(runner.session.study)
        if texts.get("consent") and store.consented(runner.token) is None and not runner.done:
            return HTMLResponse(
                templates.get_template("consent").render(
                    total=runner.k_total,
                    consent=texts["consent"],
                    base=f"{prefix}/s/{runner.token}",
                    instructions=texts.get("instructions") or default_instructions(view, runner.k_total),
                    example=instruction_example(view, shared.config.seed, lambda t: teach.media_url(runner.token, t)),
                    practice=practice.due(runner, texts),
                )
            )
        if practice.due(runner, texts):
            return HTMLResponse(
                query_page(
                    runner,
                    shared,
                    view,
                    practice.pending(runner, shared, view, texts),
                    show_belief=not texts.get("hide_belief"),
                    is_practice=True,
                )
            )
        runner.wait_ready(teach.wait_seconds)
        pending = runner.pending
        if pending is not None and not runner.done:
            store.mark_viewed(runner.token, pending.k)
            html = query_page(runner, shared, view, pending, show_belief=not texts.get("hide_belief"))
            runner.viewed(pending.k)  # its background work (speculation, sample sets) may start now
            return HTMLResponse(html)
        html = templates.get_template("wait").render(
            answered=runner.answered,
            total=runner.k_total,
            done=runner.done,
            error=runner.error,
            phase=runner.phase,
            base=f"{prefix}/s/{runner.token}",
            thanks=texts.get("thanks", ""),
            completion_code=texts.get("completion_code", ""),
        )
        return HTMLResponse(html)

    def consent(request: Request) -> Response:
        try:
            runner, _, _ = session_of(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        store.consent(runner.token)
        return RedirectResponse(f"{public}/s/{runner.token}", status_code=303)

    def status(request: Request) -> Response:
        try:
            runner, _, _ = session_of(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        pending = runner.pending
        return JSONResponse(
            {
                "ready": pending is not None,
                "k": pending.k if pending else None,
                "phase": runner.phase,
                "answered": runner.answered,
                "total": runner.k_total,
                "done": runner.done,
                "error": runner.error,
                "fingerprint": fingerprint(pending.query) if pending else None,
            }
        )

    async def answer(request: Request) -> Response:
        try:
            runner, shared, view = session_of(request)
            texts = store.texts(runner.session.study)
            if texts.get("consent") and store.consented(runner.token) is None:
                raise AnswerError(409, "agree to take part first (reload the page)")
            k, saved = parse_body(await json_body(request))
            if k == 0 or practice.due(runner, texts):  # the practice question: checked, saved apart
                if k != 0:
                    raise AnswerError(409, "answer the practice question first (reload the page)")
                alts = lambda: teach.alternatives(  # noqa: E731
                    runner.token, shared, view, practice.pending(runner, shared, view, texts).query, 0
                )
                await run_in_threadpool(practice.submit, runner, shared, view, texts, saved, alts)
                return JSONResponse({"ok": True, "answered": 0, "practice": True})

            def check(pending: Pending):
                alts = lambda: teach.alternatives(runner.token, shared, view, pending.query, pending.k)  # noqa: E731
                return learner_answer(saved, pending.query, view, alts)

            await run_in_threadpool(runner.submit, k, saved, check)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse({"ok": True, "answered": k})

    async def preview(request: Request) -> Response:
        try:
            runner, shared, view = session_of(request)
            k, saved = parse_body(await json_body(request))
            texts = store.texts(runner.session.study)
            pending = (
                practice.pending(runner, shared, view, texts)
                if k == 0 and practice.due(runner, texts)
                else runner.pending
            )
            if pending is None or pending.k != k or "controls" not in saved:
                raise AnswerError(409, "no such query to preview")

            def build() -> dict:
                traj = view.make(pending.query.state, saved["controls"])
                return {
                    "html": view.picture(traj, None),
                    "summary": view.describe(traj),
                    "features": np.asarray(traj.phi).round(6).tolist(),
                }

            body = await run_in_threadpool(build)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse(body)

    def media(request: Request) -> Response:
        token, key = request.path_params["token"], request.path_params["key"]
        traj = teach._media.get(token, {}).get(key)
        if store.session(token) is None or traj is None:
            return _error(404, "no such picture")
        _, view = teach.study(store.session(token).study)
        data, _ = view.animation(traj.state, traj.controls)
        return Response(data, media_type="image/webp", headers={"Cache-Control": "private, max-age=3600"})

    return [
        Route("/s/{token}", session_page),
        Route("/s/{token}/status", status),
        Route("/s/{token}/answer", answer, methods=["POST"]),
        Route("/s/{token}/consent", consent, methods=["POST"]),
        Route("/s/{token}/preview", preview, methods=["POST"]),
        Route("/s/{token}/media/{key}.webp", media),
    ]


def _bars(view: View, pending: Pending) -> str:
    from inquire_opt.teach.draw import bars_svg

    return bars_svg(pending.belief.mean, view.feature_names)


def _letter(i: int) -> str:
    return chr(65 + i) if i < 26 else str(i + 1)


def _editor_context(
    teach: TeachApp, token: str, shared: StudyShared, view: View, pending: Pending, media, scale
) -> dict:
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
        if edits_shown:  # start from the shown trajectory
            out["start"] = view.controls_of(q.trajectories[0])
        elif editor["kind"] != "point":  # a demonstration starts with every control at 0
            out["start"] = np.zeros((editor["segments"], len(editor["channels"]))).tolist()
        if editor["kind"] == "point":  # the interactive pizza
            out["preview"] = view.editable_picture(q.state, out["start"])
        else:
            out["preview"] = view.picture(view.make(q.state, out["start"]), media, scale=scale)
    return out
