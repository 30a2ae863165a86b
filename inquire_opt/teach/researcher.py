"""The researcher's routes of the study app (``/r/RTOKEN/...``): the dashboard, sessions and the export.

The researcher token (192 random bits, printed by ``inquire-opt teach``, one per study) is the
only key: an unknown one is a 404 whatever the route, so one study's researcher never sees
another's.  Pages are sent with ``Cache-Control: no-store`` and ``Referrer-Policy: no-referrer``
(the token is in the address).  Routes::

    GET  /r/RTOKEN                      the dashboard (it reloads its table itself)
    GET  /r/RTOKEN/table                the dashboard's table (HTML)
    GET  /r/RTOKEN/sessions.json        every session: progress, answers, times, estimate
    POST /r/RTOKEN/sessions             new sessions (form: label, count 1-50)
    POST /r/RTOKEN/sessions/RUN/withdraw  close a session (its answers stay, the export leaves it out)
    POST /r/RTOKEN/sessions/RUN/delete  remove a session and its answers (form: confirm=delete)
    GET  /r/RTOKEN/export.zip           records, answers, sessions, AUC tables and report.md
    GET  /r/RTOKEN/answers.csv          every answer with its time
"""

from __future__ import annotations

import urllib.parse
from typing import TYPE_CHECKING

from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.routing import Route

from inquire_opt.teach.answers import AnswerError
from inquire_opt.teach.bodies import bounded_body
from inquire_opt.teach.dashboard import answers_csv, dashboard_html, study_archive, study_summary, table_html

if TYPE_CHECKING:
    from inquire_opt.teach.app import TeachApp

__all__ = ["PRIVATE", "researcher_routes"]

#: headers of every researcher response
PRIVATE = {"Cache-Control": "no-store", "Referrer-Policy": "no-referrer", "X-Frame-Options": "DENY"}
#: the most sessions one form creates
MAX_NEW = 50


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status, headers=PRIVATE)


def researcher_routes(teach: TeachApp) -> list[Route]:
    """The routes under ``/r/{rtoken}``."""
    store = teach.store

    def researcher_study(request: Request) -> str:
        study = store.study_of_researcher(request.path_params["rtoken"])
        if study is None:
            raise AnswerError(404, "no such study")
        return study

    def base(request: Request) -> str:
        return f"{teach.prefix}/r/{request.path_params['rtoken']}"

    def back(request: Request) -> RedirectResponse:
        return RedirectResponse(f"{teach.public}/r/{request.path_params['rtoken']}", status_code=303, headers=PRIVATE)

    async def form(request: Request, fields: int = 8) -> dict[str, str]:
        """The urlencoded form (read without python-multipart), bounded."""
        raw = await bounded_body(request, 4096)  # a 413 while a larger one arrives
        try:
            parsed = urllib.parse.parse_qs(raw.decode("utf-8"), max_num_fields=fields)
        except (UnicodeDecodeError, ValueError):
            raise AnswerError(400, "the form is not a label") from None
        return {k: v[0] for k, v in parsed.items()}

    def session_of_run(study: str, request: Request):
        try:
            run = int(request.path_params["run"])
        except ValueError:
            raise AnswerError(404, "no such session") from None
        found = [s for s in store.sessions(study) if s.run == run]
        if not found:
            raise AnswerError(404, f"no session {run} in study {study}")
        return found[0]

    def dashboard(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return HTMLResponse(f"<h1>{exc.message}</h1>", status_code=exc.status, headers=PRIVATE)
        return HTMLResponse(dashboard_html(teach, study, base(request)), headers=PRIVATE)

    def table(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return HTMLResponse(exc.message, status_code=exc.status, headers=PRIVATE)
        return HTMLResponse(table_html(teach, study, base(request)), headers=PRIVATE)

    def sessions_json(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse(study_summary(teach, study), headers=PRIVATE)

    async def new_sessions(request: Request) -> Response:
        try:
            study = researcher_study(request)
            fields = await form(request)
            count = fields.get("count", "1").strip() or "1"
            if not count.isdigit() or not 1 <= int(count) <= MAX_NEW:
                raise AnswerError(400, f"count must be a number from 1 to {MAX_NEW}, got {count[:20]!r}")
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        for _ in range(int(count)):
            store.create_session(study, fields.get("label", "")[:200])
        return back(request)

    async def withdraw(request: Request) -> Response:
        try:
            session = session_of_run(researcher_study(request), request)
            await form(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        store.withdraw_session(session.token)
        teach.forget(session.token)
        return back(request)

    async def delete(request: Request) -> Response:
        try:
            session = session_of_run(researcher_study(request), request)
            if (await form(request)).get("confirm") != "delete":
                raise AnswerError(400, "deleting a session needs confirm=delete in the form")
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        teach.forget(session.token)
        store.delete_session(session.token)
        return back(request)

    async def export_zip(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        data = await run_in_threadpool(study_archive, teach, study)
        headers = {**PRIVATE, "Content-Disposition": f'attachment; filename="{study}-export.zip"'}
        return Response(data, media_type="application/zip", headers=headers)

    def answers(request: Request) -> Response:
        try:
            study = researcher_study(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        headers = {**PRIVATE, "Content-Disposition": f'attachment; filename="{study}-answers.csv"'}
        return Response(answers_csv(teach, study), media_type="text/csv; charset=utf-8", headers=headers)

    return [
        Route("/r/{rtoken}", dashboard),
        Route("/r/{rtoken}/table", table),
        Route("/r/{rtoken}/sessions.json", sessions_json),
        Route("/r/{rtoken}/sessions", new_sessions, methods=["POST"]),
        Route("/r/{rtoken}/sessions/{run}/withdraw", withdraw, methods=["POST"]),
        Route("/r/{rtoken}/sessions/{run}/delete", delete, methods=["POST"]),
        Route("/r/{rtoken}/export.zip", export_zip),
        Route("/r/{rtoken}/answers.csv", answers),
    ]
