"""The study app: Starlette routes over the SQLite store and one session thread per participant.

Starlette (with uvicorn) because the app is a handful of server-rendered pages and JSON
endpoints: it is small, typed and synchronous handlers run in its thread pool, which suits
the blocking NumPy work of a learning step; FastAPI's validation layer would add
nothing the answer checks here do not already do (each answer is checked against the
live query, not against a schema).

Routes (``TOKEN``: a participant's link token; ``RTOKEN``: the study's researcher token)::

    GET  /s/TOKEN                the pending query (or a progress page while the robot computes)
    GET  /s/TOKEN/status         JSON: ready, phase, answered, total, done, error
    POST /s/TOKEN/consent        the participant agrees (a study with a consent text shows it first)
    POST /s/TOKEN/answer         JSON answer to the pending query -> 200, or 4xx {"error": ...}
    POST /s/TOKEN/preview        JSON controls -> the re-simulated trajectory's picture
    GET  /s/TOKEN/media/KEY.webp a trajectory's animation (lander), for this session only
    GET  /r/RTOKEN               the researcher view: sessions and progress
    GET  /r/RTOKEN/sessions.json the same as JSON
    POST /r/RTOKEN/sessions      a new participant session

An unknown token is a 404 whatever the route, so a link reaches its own session only.
"""

from __future__ import annotations

import hashlib
import json
import threading
import urllib.parse
from typing import Any

import numpy as np
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from starlette.routing import Route

from inquire_opt.teach.answers import AnswerError, learner_answer, parse_body
from inquire_opt.teach.bodies import MAX_BODY, MAX_DEPTH, bounded_body, json_body, json_depth  # noqa: F401
from inquire_opt.teach.texts import DEFAULT_CONSENT, FAVICON, default_instructions  # noqa: F401
from inquire_opt.teach.pages import templates
from inquire_opt.teach.session import Pending, SessionRunner, StudyShared
from inquire_opt.teach.study import Store
from inquire_opt.teach.views import View, make_view
from inquire_opt.teach.widgets import widget_of

__all__ = ["TeachApp", "create_app"]


def fingerprint(query) -> str:
    """A short hash of what a query shows (its type and trajectories' features)."""
    h = hashlib.sha256(query.interaction.encode() + np.ascontiguousarray(query.trajectories.phi).tobytes())
    return h.hexdigest()[:16]


class TeachApp:
    """The app's state: the store, each study's shared data and view, the session threads."""

    def __init__(self, store: Store, *, wait_seconds: float = 2.0) -> None:
        self.store, self.wait_seconds = store, wait_seconds
        self.prefix = ""  # the public path prefix of every link (create_app sets it from the base URL)
        self._lock = threading.Lock()
        self._studies: dict[str, tuple[StudyShared, View]] = {}
        self._runners: dict[str, SessionRunner] = {}
        self._alternatives: dict[tuple[str, int], Any] = {}
        self._media: dict[str, dict[str, Any]] = {}

    def study(self, name: str) -> tuple[StudyShared, View]:
        with self._lock:
            if name not in self._studies:
                config = self.store.study(name)
                self._studies[name] = (StudyShared(name, config), make_view(config.make_domain()))
            return self._studies[name]

    def runner(self, token: str) -> SessionRunner | None:
        """The running session of ``token`` (started, and resumed from its saved answers, on first use)."""
        with self._lock:
            if token in self._runners:
                return self._runners[token]
        session = self.store.session(token)
        if session is None:
            return None
        shared, _ = self.study(session.study)
        replay_views: dict[int, View] = {}

        def decode(saved, query, domain):
            view = replay_views.setdefault(id(domain), make_view(domain))
            return learner_answer(saved, query, view, lambda: self.alternatives(token, shared, view, query, None))

        with self._lock:
            if token not in self._runners:
                self._runners[token] = SessionRunner(shared, session, self.store, decode)
                self._runners[token].start()
            return self._runners[token]

    def alternatives(self, token: str, shared: StudyShared, view: View, query, k: int | None):
        run = self.store.session(token).run
        k = k if k is not None else self._runners[token].asked
        key = (token, k)
        if key not in self._alternatives:
            self._alternatives[key] = view.alternatives(query, k, shared.config.seed, run)
        return self._alternatives[key]

    def media_url(self, token: str, traj) -> str:
        key = hashlib.sha256(repr(traj.state).encode() + np.ascontiguousarray(traj.controls).tobytes()).hexdigest()[:20]
        store = self._media.setdefault(token, {})
        store[key] = traj
        if len(store) > 200:
            store.pop(next(iter(store)))
        return f"{self.prefix}/s/{token}/media/{key}.webp"


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def create_app(store: Store, *, base_url: str | None = None, **options: Any) -> Starlette:
    """The app over ``store``; ``base_url``: the public address participant links are built on
    (default ``http://127.0.0.1:8765``; never the request's Host header)."""
    teach = TeachApp(store, **options)
    public = (base_url or "http://127.0.0.1:8765").rstrip("/")
    prefix = teach.prefix = urllib.parse.urlsplit(public).path.rstrip("/")  # the path a reverse proxy serves under

    def session_of(request: Request) -> tuple[SessionRunner, StudyShared, View]:
        runner = teach.runner(request.path_params["token"])
        if runner is None:
            raise AnswerError(404, "no such session")
        shared, view = teach.study(runner.session.study)
        return runner, shared, view

    def query_page(runner: SessionRunner, shared: StudyShared, view: View, pending: Pending, *,
                   show_belief: bool = True) -> str:
        token, q = runner.token, pending.query
        kind, widget = q.kind, widget_of(q.kind)
        media = lambda traj: teach.media_url(token, traj)  # noqa: E731
        shows_all = q.samples is not None and len(q.trajectories) == len(q.samples) and widget.needs_editor
        shown = [] if shows_all else [q.trajectories[i] for i in range(len(q.trajectories))]  # a demonstration: the state
        scale = view.scale(shown + [pending.best]) if shown else None
        pictures = [view.picture(t, media, scale=scale) for t in shown]
        context: dict[str, Any] = {"pictures": pictures, "letters": [_letter(i) for i in range(max(len(shown), 1))],
                                   "interaction": kind, "prompt": kind.prompt, "labels": [], "editor": None,
                                   "alternatives": [], "start": None, "preview": "", "summary": "", "state_picture": ""}
        if widget.needs_editor:
            context.update(_editor_context(teach, token, shared, view, pending, media, scale))
        else:
            context["labels"] = kind.choice_labels(q)
        return templates.get_template("query").render(
            domain=shared.config.domain, k=pending.k, total=runner.k_total, remaining=runner.k_total - pending.k,
            name=kind.name, prompt=kind.prompt or f"Answer this {kind.label or kind.name}.",
            widget_html=templates.from_string(widget.template).render(**context),
            widget_script=templates.from_string(widget.script).render(**context) if widget.script else "",
            editor=context["editor"], start=context["start"], fingerprint=fingerprint(q), show_belief=show_belief,
            bars=_bars(view, pending), best=view.picture(pending.best, media, scale=scale), base=f"{prefix}/s/{token}")

    def session_page(request: Request) -> Response:
        try:
            runner, shared, view = session_of(request)
        except AnswerError as exc:
            return HTMLResponse(f"<h1>{exc.message}</h1>", status_code=exc.status)
        texts = store.texts(runner.session.study)
        if texts.get("consent") and store.consented(runner.token) is None and not runner.done:
            return HTMLResponse(templates.get_template("consent").render(
                total=runner.k_total, consent=texts["consent"], base=f"{prefix}/s/{runner.token}",
                instructions=texts.get("instructions") or default_instructions(view, runner.k_total)))
        runner.wait_ready(teach.wait_seconds)
        pending = runner.pending
        if pending is not None and not runner.done:
            store.mark_viewed(runner.token, pending.k)
            return HTMLResponse(query_page(runner, shared, view, pending, show_belief=not texts.get("hide_belief")))
        html = templates.get_template("wait").render(
            answered=runner.answered, total=runner.k_total, done=runner.done, error=runner.error, phase=runner.phase,
            base=f"{prefix}/s/{runner.token}", thanks=texts.get("thanks", ""),
            completion_code=texts.get("completion_code", ""))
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
        return JSONResponse({"ready": pending is not None, "k": pending.k if pending else None, "phase": runner.phase,
                             "answered": runner.answered, "total": runner.k_total, "done": runner.done,
                             "error": runner.error,
                             "fingerprint": fingerprint(pending.query) if pending else None})

    async def answer(request: Request) -> Response:
        try:
            runner, shared, view = session_of(request)
            if store.texts(runner.session.study).get("consent") and store.consented(runner.token) is None:
                raise AnswerError(409, "agree to take part first (reload the page)")
            k, saved = parse_body(await json_body(request))

            def check(pending: Pending):
                alts = lambda: teach.alternatives(runner.token, shared, view, pending.query, pending.k)  # noqa: E731
                return learner_answer(saved, pending.query, view, alts)

            await run_in_threadpool(runner.submit, k, saved, check)
        except AnswerError as exc:
            return _error(exc.status, exc.message)
        return JSONResponse({"ok": True, "answered": k})

    async def preview(request: Request) -> Response:
        try:
            runner, _, view = session_of(request)
            k, saved = parse_body(await json_body(request))
            pending = runner.pending
            if pending is None or pending.k != k or "controls" not in saved:
                raise AnswerError(409, "no such query to preview")

            def build() -> dict:
                traj = view.make(pending.query.state, saved["controls"])
                return {"html": view.picture(traj, None), "summary": view.describe(traj),
                        "features": np.asarray(traj.phi).round(6).tolist()}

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

    def index(request: Request) -> Response:
        return HTMLResponse(templates.get_template("index").render())

    def favicon(request: Request) -> Response:
        return Response(FAVICON, media_type="image/svg+xml", headers={"Cache-Control": "public, max-age=86400"})

    routes = [
        Route("/", index),
        Route("/favicon.ico", favicon),
        Route("/s/{token}", session_page),
        Route("/s/{token}/status", status),
        Route("/s/{token}/answer", answer, methods=["POST"]),
        Route("/s/{token}/consent", consent, methods=["POST"]),
        Route("/s/{token}/preview", preview, methods=["POST"]),
        Route("/s/{token}/media/{key}.webp", media),
        Route("/r/{rtoken}", researcher),
        Route("/r/{rtoken}/sessions.json", researcher_json),
        Route("/r/{rtoken}/sessions", new_session, methods=["POST"]),
    ]
    app = Starlette(routes=routes)
    app.state.teach = teach
    return app


def _bars(view: View, pending: Pending) -> str:
    from inquire_opt.teach.draw import bars_svg

    return bars_svg(pending.belief.mean, view.feature_names)


def _letter(i: int) -> str:
    return chr(65 + i) if i < 26 else str(i + 1)


def _editor_context(teach: TeachApp, token: str, shared: StudyShared, view: View, pending: Pending, media,
                    scale) -> dict:
    """The editor widget's context: the domain's editor starting from the shown trajectory
    (a type that ``edits_shown``) or from rest, and alternatives to pick among."""
    q = pending.query
    edits_shown = bool(getattr(q.kind, "edits_shown", False))
    editor = view.editor_spec(q.state)
    out: dict[str, Any] = {"editor": editor, "alternatives": [], "start": None, "preview": "", "summary": "",
                           "state_picture": "" if edits_shown else view.state_picture(q.state, media)}
    if editor is None or (edits_shown and editor["kind"] == "sliders"):
        alts = teach.alternatives(token, shared, view, q, pending.k)
        out["alternatives"] = [{"picture": view.picture(alts[i], media, scale=scale),
                                "controls": json.dumps(view.controls_of(alts[i]))} for i in range(len(alts))]
    if editor is not None:
        if edits_shown:  # start from the shown trajectory
            out["start"] = view.controls_of(q.trajectories[0])
        elif editor["kind"] == "sliders":  # a demonstration starts with every control at 0
            out["start"] = np.zeros((editor["segments"], len(editor["channels"]))).tolist()
        if editor["kind"] == "point":  # the interactive pizza
            out["preview"] = view.editable_picture(q.state, out["start"])
        else:
            out["preview"] = view.picture(view.make(q.state, out["start"]), media, scale=scale)
    return out
