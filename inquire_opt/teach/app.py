"""The study app: Starlette routes over the SQLite store and one session thread per participant.

This module holds the app's state (:class:`TeachApp`) and assembles the routes: the
participant's (:mod:`inquire_opt.teach.participant`) and the researcher's
(:mod:`inquire_opt.teach.researcher`).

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
    GET  /r/RTOKEN               the researcher's dashboard (its other routes: inquire_opt.teach.researcher)

An unknown token is a 404 whatever the route, so a link reaches its own session only; a
session the researcher withdrew is a 410.  Behind a reverse proxy on a path (``base_url``
with a path), a request for that path is served with it stripped or as it came.
"""

from __future__ import annotations

import contextlib
import hashlib
import threading
import urllib.parse
from typing import Any

import numpy as np
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, Response
from starlette.routing import Route

from inquire_opt.teach.answers import AnswerError, learner_answer
from inquire_opt.teach.background import BACKGROUNDS, Background, PooledAnimations, domain_blob
from inquire_opt.teach.bodies import MAX_BODY, MAX_DEPTH, json_depth  # noqa: F401  (re-exported)
from inquire_opt.teach.pages import templates
from inquire_opt.teach.participant import fingerprint, participant_routes  # noqa: F401  (fingerprint re-exported)
from inquire_opt.teach.researcher import researcher_routes
from inquire_opt.teach.session import SessionRunner, StudyShared
from inquire_opt.teach.speculation import shared_pool
from inquire_opt.teach.study import Store
from inquire_opt.teach.texts import FAVICON
from inquire_opt.teach.views import View, make_view

__all__ = ["TeachApp", "create_app"]


class TeachApp:
    """The app's state: the store, each study's shared data and view, the session threads."""

    def __init__(
        self,
        store: Store,
        *,
        wait_seconds: float = 2.0,
        speculate: bool = True,
        ahead: int = 3,
        background: str = "processes",
    ) -> None:
        """``speculate``: compute the next query for both answers of a two-answer question while
        the person looks (:mod:`inquire_opt.teach.speculation`; the records are the same without);
        ``ahead``: the sample sets a session draws ahead in the background; ``background``:
        ``"processes"`` draws them, and renders animations, in worker processes
        (:mod:`inquire_opt.teach.background`), ``"threads"`` in the server's own process."""
        if background not in BACKGROUNDS:
            raise ValueError(f"background must be one of {', '.join(BACKGROUNDS)}, got {background!r}")
        self.store, self.wait_seconds, self.speculate, self.ahead = store, wait_seconds, speculate, ahead
        self.background = Background() if background == "processes" else None
        self.public = "http://127.0.0.1:8765"  # the public address of links (create_app sets it)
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
                domain = config.make_domain()
                blob = domain_blob(domain) if self.background is not None else None  # before the view uses it
                view = make_view(domain)
                pooled = callable(getattr(view, "animation", None)) and getattr(view, "animations_in_workers", True)
                if self.background is not None and blob is not None and pooled:
                    PooledAnimations(view, self.background.pictures, blob).install()
                self._studies[name] = (StudyShared(name, config), view)
            return self._studies[name]

    def runner(self, token: str) -> SessionRunner | None:
        """The running session of ``token`` (started, and resumed from its saved answers, on first use)."""
        session = self.store.session(token)
        if session is None:  # never made, or deleted
            self.forget(token)
            return None
        if session.withdrawn is not None:
            raise AnswerError(410, "this session was closed by the researcher; thank you for taking part")
        with self._lock:
            if token in self._runners:
                return self._runners[token]
        shared, _ = self.study(session.study)
        replay_views: dict[int, View] = {}

        def decode(saved, query, domain):
            view = replay_views.setdefault(id(domain), make_view(domain))
            return learner_answer(saved, query, view, lambda: self.alternatives(token, shared, view, query, None))

        with self._lock:
            if token not in self._runners:
                self._runners[token] = SessionRunner(
                    shared,
                    session,
                    self.store,
                    decode,
                    speculate=self.speculate,
                    pool=shared_pool() if self.speculate else None,
                    ahead=self.ahead,
                    prepare=lambda query, belief, cancelled: self.prepare_pictures(
                        session.study, query, belief, cancelled
                    ),
                    workers=self.background.samples if self.background is not None else None,
                    show_ahead=(
                        (lambda query, belief: self.prepare_pictures(session.study, query, belief, urgent=True))
                        if self.background is not None
                        else None
                    ),
                )
                self._runners[token].start()
            return self._runners[token]

    def forget(self, token: str) -> None:
        """Drop what this server holds of session ``token`` (withdrawn or deleted): its runner
        (its thread, waiting for an answer that never comes, is a daemon), alternatives and pictures."""
        with self._lock:
            runner = self._runners.pop(token, None)
            self._media.pop(token, None)
            for key in [key for key in self._alternatives if key[0] == token]:
                del self._alternatives[key]
        stop = getattr(runner, "stop", None)
        if callable(stop):
            stop()

    def alternatives(self, token: str, shared: StudyShared, view: View, query, k: int | None):
        session = self.store.session(token)
        if session is None:  # deleted by the researcher while its page was open
            raise AnswerError(404, "no such session")
        run = session.run
        k = k if k is not None else self._runners[token].asked
        key = (token, k)
        if key not in self._alternatives:
            self._alternatives[key] = view.alternatives(query, k, shared.config.seed, run)
        return self._alternatives[key]

    def prepare_pictures(self, study: str, query, belief, cancelled=lambda: False, *, urgent: bool = False) -> None:
        """Render the animations a two-answer query's page will ask for (its trajectories and
        the best under ``belief``) into the view's cache, off the request path (a speculative
        branch's next query, while the person looks at the current one; with worker processes,
        also each query as it is shown, ``urgent``).  With worker processes it returns at once."""
        from inquire_opt.teach.speculation import two_answers

        _, view = self.study(study)
        animation = getattr(view, "animation", None)  # the views that show films (lander, frames) have one
        # a frames view of a domain that renders no frames shows observations: nothing to render
        if not callable(animation) or not getattr(view, "shows_films", True) or not two_answers(query):
            return
        samples = query.samples if query.samples is not None else query.trajectories
        best = samples[int(np.argmax(samples.phi @ belief.mean))]
        ahead = getattr(view, "animation_ahead", None)  # the workers' (PooledAnimations)
        for traj in [query.trajectories[i] for i in range(len(query.trajectories))] + [best]:
            if cancelled():
                return
            if ahead is not None:
                ahead(traj.state, traj.controls, urgent=urgent, cancelled=None if urgent else cancelled)
            else:
                animation(traj.state, traj.controls)

    def close(self) -> None:
        """Stop the background workers (the app is shutting down; the sessions' answers are saved)."""
        if self.background is not None:
            self.background.close()

    def media_url(self, token: str, traj) -> str:
        key = hashlib.sha256(repr(traj.state).encode() + np.ascontiguousarray(traj.controls).tobytes()).hexdigest()[:20]
        store = self._media.setdefault(token, {})
        store[key] = traj
        if len(store) > 200:
            store.pop(next(iter(store)))
        return f"{self.prefix}/s/{token}/media/{key}.webp"


def create_app(store: Store, *, base_url: str | None = None, **options: Any) -> Starlette:
    """The app over ``store``; ``base_url``: the public address participant links are built on
    (default ``http://127.0.0.1:8765``; never the request's Host header)."""
    teach = TeachApp(store, **options)
    teach.public = (base_url or "http://127.0.0.1:8765").rstrip("/")
    teach.prefix = urllib.parse.urlsplit(teach.public).path.rstrip("/")  # the path a reverse proxy serves under

    def index(request: Request) -> Response:
        return HTMLResponse(templates.get_template("index").render())

    def favicon(request: Request) -> Response:
        return Response(FAVICON, media_type="image/svg+xml", headers={"Cache-Control": "public, max-age=86400"})

    @contextlib.asynccontextmanager
    async def lifespan(app):
        if teach.background is not None:
            teach.background.start()  # the worker processes start and end with the app
        yield
        teach.close()

    routes = [Route("/", index), Route("/favicon.ico", favicon), *participant_routes(teach), *researcher_routes(teach)]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.teach = teach
    if teach.prefix:
        app.add_middleware(_StripPrefix, prefix=teach.prefix)
    return app


class _StripPrefix:
    """Behind a reverse proxy on a path (``--base-url https://host/inquire``): a request for
    ``/inquire/s/...`` is served as ``/s/...``, so a proxy may pass the path on as it came
    (nginx ``proxy_pass http://127.0.0.1:8765;``) or strip the prefix itself
    (``proxy_pass http://127.0.0.1:8765/;``)."""

    def __init__(self, app, prefix: str) -> None:
        self.app, self.prefix = app, prefix

    async def __call__(self, scope, receive, send):
        if scope["type"] in ("http", "websocket"):
            path = scope.get("path", "")
            if path == self.prefix or path.startswith(self.prefix + "/"):
                rest = path[len(self.prefix) :] or "/"
                scope = {**scope, "path": rest, "raw_path": rest.encode("latin-1")}
        await self.app(scope, receive, send)
