"""The researcher's routes of the study app (``/r/RTOKEN/...``): a study's sessions and new
sessions.  The researcher token (192 random bits, printed by ``inquire-opt teach``) is the only
key: an unknown one is a 404."""

from __future__ import annotations

import urllib.parse
from typing import TYPE_CHECKING

from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.routing import Route

from inquire_opt.teach.answers import AnswerError
from inquire_opt.teach.bodies import bounded_body
from inquire_opt.teach.pages import templates

if TYPE_CHECKING:
    from inquire_opt.teach.app import TeachApp

__all__ = ["researcher_routes"]


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def researcher_routes(teach: "TeachApp") -> list[Route]:
    """The routes under ``/r/{rtoken}``."""
    store, public, prefix = teach.store, teach.public, teach.prefix

    def researcher_study(request: Request) -> str:
        study = store.study_of_researcher(request.path_params["rtoken"])
        if study is None:
            raise AnswerError(404, "no such study")
        return study

    def sessions_info(request: Request, study: str) -> list[dict]:
        out = []
        for s in store.sessions(study):
            runner = teach._runners.get(s.token)
            if s.finished:
                state = "finished"
            elif runner is not None:
                state = runner.error or runner.phase
            else:  # no thread since this server started: it resumes when the link is opened
                state = "not opened yet" if not store.count_answers(s.token) else "paused (resumes when opened)"
            out.append({"run": s.run, "label": s.label, "agent": s.agent, "answered": store.count_answers(s.token),
                        "state": state, "link": f"{public}/s/{s.token}"})
        return out

    def researcher(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return HTMLResponse(f"<h1>{exc.message}</h1>", status_code=exc.status)
        html = templates.get_template("researcher").render(
            study=study, config=store.study(study), sessions=sessions_info(request, study),
            base=f"{prefix}/r/{request.path_params['rtoken']}")
        return HTMLResponse(html)

    def researcher_json(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse({"study": study, "sessions": sessions_info(request, study)})

    async def new_session(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        try:  # the form is urlencoded: read it without python-multipart
            form = urllib.parse.parse_qs((await bounded_body(request, 4096)).decode("utf-8"), max_num_fields=8)
        except (AnswerError, UnicodeDecodeError, ValueError):
            return _error(400, "the form is not a label")
        store.create_session(study, form.get("label", [""])[0][:200])
        return RedirectResponse(f"{public}/r/{request.path_params['rtoken']}", status_code=303)

    return [
        Route("/r/{rtoken}", researcher),
        Route("/r/{rtoken}/sessions.json", researcher_json),
        Route("/r/{rtoken}/sessions", new_session, methods=["POST"]),
    ]
