"""The participant's routes of the study app (``/s/TOKEN/...``): the question page, its status,
consent, answers, previews and pictures.  A link's token reaches its own session only: an
unknown token is a 404 whatever the route.

:class:`ParticipantPages` holds one handler per route; the question page itself is rendered by
:mod:`inquire_opt.teach.query_page`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.routing import Route

from inquire_opt.core.types import TrajectorySet
from inquire_opt.teach.answers import AnswerError, learner_answer, parse_body
from inquire_opt.teach.bodies import json_body
from inquire_opt.teach.pages import templates
from inquire_opt.teach.practice import PracticeQuestions
from inquire_opt.teach.query_page import fingerprint, query_page
from inquire_opt.teach.session import Pending, SessionRunner, StudyShared
from inquire_opt.teach.texts import default_instructions, instruction_example
from inquire_opt.teach.views import View

if TYPE_CHECKING:
    from inquire_opt.teach.app import TeachApp

__all__ = ["ParticipantPages", "participant_routes", "fingerprint"]  # fingerprint: from teach.query_page


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def participant_routes(teach: TeachApp) -> list[Route]:
    """The routes under ``/s/{token}``; links are built on ``teach.public`` and ``teach.prefix``."""
    return ParticipantPages(teach).routes()


class ParticipantPages:
    """The handlers of the participant's routes over one app's state (one method per route)."""

    def __init__(self, teach: TeachApp) -> None:
        self.teach, self.store = teach, teach.store
        self.practice = PracticeQuestions(teach.store)  # the practice question before query 1 (never learned from)

    def routes(self) -> list[Route]:
        return [
            Route("/s/{token}", self.session_page),
            Route("/s/{token}/status", self.status),
            Route("/s/{token}/answer", self.answer, methods=["POST"]),
            Route("/s/{token}/consent", self.consent, methods=["POST"]),
            Route("/s/{token}/preview", self.preview, methods=["POST"]),
            Route("/s/{token}/media/{key}.webp", self.media),
        ]

    def session_of(self, request: Request) -> tuple[SessionRunner, StudyShared, View]:
        """The session of the request's token, its study's shared data and view; a 404 (unknown
        token) or 410 (withdrawn) as an :class:`AnswerError`."""
        runner = self.teach.runner(request.path_params["token"])
        if runner is None:
            raise AnswerError(404, "no such session")
        shared, view = self.teach.study(runner.session.study)
        return runner, shared, view

    def _base(self, runner: SessionRunner) -> str:
        return f"{self.teach.prefix}/s/{runner.token}"

    # GET /s/TOKEN: the consent page, the practice question, the pending query or the progress page

    def session_page(self, request: Request) -> Response:
        try:
            runner, shared, view = self.session_of(request)
        except AnswerError as exc:
            return HTMLResponse(f"<h1>{exc.message}</h1>", status_code=exc.status)
        texts = self.store.texts(runner.session.study)
        if texts.get("consent") and self.store.consented(runner.token) is None and not runner.done:
            return HTMLResponse(self.consent_page(runner, shared, view, texts))
        if self.practice.due(runner, texts):
            question = self.practice.pending(runner, shared, view, texts)
            show_belief = not texts.get("hide_belief")
            return HTMLResponse(
                query_page(self.teach, runner, shared, view, question, show_belief=show_belief, is_practice=True)
            )
        runner.wait_ready(self.teach.wait_seconds)
        pending = runner.pending
        if pending is not None and not runner.done:
            return HTMLResponse(self.pending_query_page(runner, shared, view, pending, texts))
        return HTMLResponse(self.progress_page(runner, texts))

    def consent_page(self, runner: SessionRunner, shared: StudyShared, view: View, texts: dict[str, Any]) -> str:
        """The consent text with the instructions and an example, before the first question."""
        token = runner.token
        return templates.get_template("consent").render(
            total=runner.k_total,
            consent=texts["consent"],
            base=self._base(runner),
            instructions=texts.get("instructions") or default_instructions(view, runner.k_total),
            example=instruction_example(view, shared.config.seed, lambda t: self.teach.media_url(token, t)),
            practice=self.practice.due(runner, texts),
        )

    def pending_query_page(
        self, runner: SessionRunner, shared: StudyShared, view: View, pending: Pending, texts: dict[str, Any]
    ) -> str:
        """The page of the session's pending query, marked viewed (its time to answer starts now)."""
        self.store.mark_viewed(runner.token, pending.k)
        html = query_page(self.teach, runner, shared, view, pending, show_belief=not texts.get("hide_belief"))
        runner.viewed(pending.k)  # its background work (speculation, sample sets) may start now
        return html

    def progress_page(self, runner: SessionRunner, texts: dict[str, Any]) -> str:
        """While the robot computes the next query (it reloads itself), or the end: thanks, a failure."""
        return templates.get_template("wait").render(
            answered=runner.answered,
            total=runner.k_total,
            done=runner.done,
            error=runner.error,
            phase=runner.phase,
            base=self._base(runner),
            thanks=texts.get("thanks", ""),
            completion_code=texts.get("completion_code", ""),
        )

    # POST /s/TOKEN/consent, GET /s/TOKEN/status

    def consent(self, request: Request) -> Response:
        try:
            runner, _, _ = self.session_of(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        self.store.consent(runner.token)
        return RedirectResponse(f"{self.teach.public}/s/{runner.token}", status_code=303)

    def status(self, request: Request) -> Response:
        try:
            runner, _, _ = self.session_of(request)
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

    # POST /s/TOKEN/answer

    async def answer(self, request: Request) -> Response:
        try:
            runner, shared, view = self.session_of(request)
            texts = self.store.texts(runner.session.study)
            if texts.get("consent") and self.store.consented(runner.token) is None:
                raise AnswerError(409, "agree to take part first (reload the page)")
            k, saved = parse_body(await json_body(request))
            if k == 0 or self.practice.due(runner, texts):  # the practice question: checked, saved apart
                await self._answer_practice(runner, shared, view, texts, k, saved)
                return JSONResponse({"ok": True, "answered": 0, "practice": True})

            def check(pending: Pending) -> Any:
                def alternatives() -> TrajectorySet:
                    return self.teach.alternatives(runner.token, shared, view, pending.query, pending.k)

                return learner_answer(saved, pending.query, view, alternatives)

            await run_in_threadpool(runner.submit, k, saved, check)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse({"ok": True, "answered": k})

    async def _answer_practice(
        self,
        runner: SessionRunner,
        shared: StudyShared,
        view: View,
        texts: dict[str, Any],
        k: int,
        saved: dict[str, Any],
    ) -> None:
        """Check and save the answer to the practice question (query 0); a 409 for another query."""
        if k != 0:
            raise AnswerError(409, "answer the practice question first (reload the page)")

        def alternatives() -> TrajectorySet:
            return self.teach.alternatives(
                runner.token, shared, view, self.practice.pending(runner, shared, view, texts).query, 0
            )

        await run_in_threadpool(self.practice.submit, runner, shared, view, texts, saved, alternatives)

    # POST /s/TOKEN/preview, GET /s/TOKEN/media/KEY.webp

    async def preview(self, request: Request) -> Response:
        try:
            runner, shared, view = self.session_of(request)
            k, saved = parse_body(await json_body(request))
            pending = self._previewed(runner, shared, view, k)
            if pending is None or pending.k != k or "controls" not in saved:
                raise AnswerError(409, "no such query to preview")
            body = await run_in_threadpool(_preview, view, pending, saved["controls"])
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse(body)

    def _previewed(self, runner: SessionRunner, shared: StudyShared, view: View, k: int) -> Pending | None:
        """The query a preview of query ``k`` is for: the practice question (k = 0, while due) or the pending one."""
        texts = self.store.texts(runner.session.study)
        if k == 0 and self.practice.due(runner, texts):
            return self.practice.pending(runner, shared, view, texts)
        return runner.pending

    def media(self, request: Request) -> Response:
        token, key = request.path_params["token"], request.path_params["key"]
        traj = self.teach._media.get(token, {}).get(key)
        session = self.store.session(token)
        if session is None or traj is None:
            return _error(404, "no such picture")
        _, view = self.teach.study(session.study)
        animation = getattr(view, "animation", None)  # the views that show films (lander, frames) have one
        if not callable(animation):
            return _error(404, "no such picture")
        data, _ = animation(traj.state, traj.controls)
        return Response(data, media_type="image/webp", headers={"Cache-Control": "private, max-age=3600"})


def _preview(view: View, pending: Pending, controls: Any) -> dict[str, Any]:
    """The trajectory a person's ``controls`` make from ``pending``'s state: its picture, summary and features."""
    traj = view.make(pending.query.state, controls)
    return {
        "html": view.picture(traj, None),
        "summary": view.describe(traj),
        "features": np.asarray(traj.phi).round(6).tolist(),
    }
