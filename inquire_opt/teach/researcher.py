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
from inquire_opt.teach.study import SessionRow

if TYPE_CHECKING:
    from inquire_opt.teach.app import TeachApp

__all__ = ["PRIVATE", "ResearcherPages", "researcher_routes", "read_form"]

#: headers of every researcher response
PRIVATE = {"Cache-Control": "no-store", "Referrer-Policy": "no-referrer", "X-Frame-Options": "DENY"}
#: the most sessions one form creates
MAX_NEW = 50


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status, headers=PRIVATE)


def researcher_routes(teach: TeachApp) -> list[Route]:
    """The routes under ``/r/{rtoken}``."""
    return ResearcherPages(teach).routes()


async def read_form(request: Request, fields: int = 8) -> dict[str, str]:
    """The request's urlencoded form (read without python-multipart), bounded: a 413 while a
    larger one arrives, a 400 for one that is not text or has more than ``fields`` fields."""
    raw = await bounded_body(request, 4096)
    try:
        parsed = urllib.parse.parse_qs(raw.decode("utf-8"), max_num_fields=fields)
    except (UnicodeDecodeError, ValueError):
        raise AnswerError(400, "the form is not a label") from None
    return {k: v[0] for k, v in parsed.items()}


def _attachment(study: str, what: str) -> dict[str, str]:
    """The headers of a download named ``STUDY-WHAT``."""
    return {**PRIVATE, "Content-Disposition": f'attachment; filename="{study}-{what}"'}


class ResearcherPages:
    """The handlers of the researcher's routes over one app's state (one method per route)."""

    def __init__(self, teach: TeachApp) -> None:
        self.teach, self.store = teach, teach.store

    def routes(self) -> list[Route]:
        return [
            Route("/r/{rtoken}", self.dashboard),
            Route("/r/{rtoken}/table", self.table),
            Route("/r/{rtoken}/sessions.json", self.sessions_json),
            Route("/r/{rtoken}/sessions", self.new_sessions, methods=["POST"]),
            Route("/r/{rtoken}/sessions/{run}/withdraw", self.withdraw, methods=["POST"]),
            Route("/r/{rtoken}/sessions/{run}/delete", self.delete, methods=["POST"]),
            Route("/r/{rtoken}/export.zip", self.export_zip),
            Route("/r/{rtoken}/answers.csv", self.answers),
        ]

    def study_of(self, request: Request) -> str:
        """The study of the request's researcher token; a 404 as an :class:`AnswerError` for an unknown one."""
        study = self.store.study_of_researcher(request.path_params["rtoken"])
        if study is None:
            raise AnswerError(404, "no such study")
        return study

    def session_of_run(self, study: str, request: Request) -> SessionRow:
        """The session of the request's run number in ``study``; a 404 for none."""
        try:
            run = int(request.path_params["run"])
        except ValueError:
            raise AnswerError(404, "no such session") from None
        found = [s for s in self.store.sessions(study) if s.run == run]
        if not found:
            raise AnswerError(404, f"no session {run} in study {study}")
        return found[0]

    def _base(self, request: Request) -> str:
        return f"{self.teach.prefix}/r/{request.path_params['rtoken']}"

    def _back(self, request: Request) -> RedirectResponse:
        """Back to the dashboard (after a form)."""
        url = f"{self.teach.public}/r/{request.path_params['rtoken']}"
        return RedirectResponse(url, status_code=303, headers=PRIVATE)

    # the pages: the dashboard, its table, the sessions as JSON

    def dashboard(self, request: Request) -> Response:
        try:
            study = self.study_of(request)
        except AnswerError as exc:
            return HTMLResponse(f"<h1>{exc.message}</h1>", status_code=exc.status, headers=PRIVATE)
        return HTMLResponse(dashboard_html(self.teach, study, self._base(request)), headers=PRIVATE)

    def table(self, request: Request) -> Response:
        try:
            study = self.study_of(request)
        except AnswerError as exc:
            return HTMLResponse(exc.message, status_code=exc.status, headers=PRIVATE)
        return HTMLResponse(table_html(self.teach, study, self._base(request)), headers=PRIVATE)

    def sessions_json(self, request: Request) -> Response:
        try:
            study = self.study_of(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse(study_summary(self.teach, study), headers=PRIVATE)

    # the forms: new sessions, withdraw one, delete one

    async def new_sessions(self, request: Request) -> Response:
        try:
            study = self.study_of(request)
            fields = await read_form(request)
            count = fields.get("count", "1").strip() or "1"
            if not count.isdigit() or not 1 <= int(count) <= MAX_NEW:
                raise AnswerError(400, f"count must be a number from 1 to {MAX_NEW}, got {count[:20]!r}")
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        for _ in range(int(count)):
            self.store.create_session(study, fields.get("label", "")[:200])
        return self._back(request)

    async def withdraw(self, request: Request) -> Response:
        try:
            session = self.session_of_run(self.study_of(request), request)
            await read_form(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        self.store.withdraw_session(session.token)
        self.teach.forget(session.token)
        return self._back(request)

    async def delete(self, request: Request) -> Response:
        try:
            session = self.session_of_run(self.study_of(request), request)
            if (await read_form(request)).get("confirm") != "delete":
                raise AnswerError(400, "deleting a session needs confirm=delete in the form")
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        self.teach.forget(session.token)
        self.store.delete_session(session.token)
        return self._back(request)

    # the downloads

    async def export_zip(self, request: Request) -> Response:
        try:
            study = self.study_of(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        data = await run_in_threadpool(study_archive, self.teach, study)
        return Response(data, media_type="application/zip", headers=_attachment(study, "export.zip"))

    def answers(self, request: Request) -> Response:
        try:
            study = self.study_of(request)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        csv = answers_csv(self.teach, study)
        return Response(csv, media_type="text/csv; charset=utf-8", headers=_attachment(study, "answers.csv"))
