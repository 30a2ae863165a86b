"""The study app's GIL-bound work in worker processes: sample sets and animations.

Drawing a sample set (the lander: N Box2D rollouts, about 4 s at N = 1000) and rendering an
animation (a rollout drawn frame by frame, then encoded) are Python loops that hold the GIL:
in the serving process they slow every page, answer and speculative step of every session.
:class:`Background` runs them in worker processes instead, in two lanes:

- ``samples``: the sample sets a session draws ahead (:class:`~inquire_opt.teach.samples.LazySamples`)
  (``Background(samples_nice=n)`` runs them ``n`` below the server's priority; the default is
  the same priority: with other work on the machine, lowered ones starve, and a person who
  answers fast then waits for the sets);
- ``pictures``: the lander's animations (:class:`PooledAnimations`), rendered in parallel and
  ahead: the pending query's as soon as it is known, a speculative branch's next query's as
  soon as the branch has selected it.

Each lane (a :class:`~inquire_opt.teach.worker_pool.WorkerPool`) has a worker per core (at most
4), started once (when the lane is first used, every worker at once, with
``OPENBLAS_NUM_THREADS=1`` in its environment: the spawn start method, so no thread of the
server is forked) and shut down with the app (:meth:`Background.close`).  A lane keeps its queue itself and hands a worker one job at a time, so a job the person waits
for (``urgent``) goes before the work ahead, and work no longer wanted (a dropped branch's
pictures: its ``cancelled()``) is never started.

The same results: a worker computes on a copy of a fresh domain instance (pickled once; the
domains pickle without their caches) with the same code as the in-process path: a sample set
from its own seed stream (:func:`~inquire_opt.teach.samples.draw_sample_set`), an animation by
the view's own ``animation`` (``make_view`` of the copy).  A worker that dies, or a lane shut
down, fails the jobs it held with a :class:`BackgroundError` that says so (never a wait
without end); the lane then starts new workers for the next job.
"""

from __future__ import annotations

import hashlib
import pickle
import threading
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from inquire_opt.teach.worker_pool import WAIT_LIMIT, BackgroundError, WorkerPool, worker_count

__all__ = ["Background", "BackgroundError", "WorkerPool", "PooledAnimations", "domain_blob", "BACKGROUNDS"]
__all__ += ["WAIT_LIMIT", "worker_count"]  # the lane's, from inquire_opt.teach.worker_pool

#: the app's ``background`` options: worker processes, or the serving process's own threads
BACKGROUNDS = ("processes", "threads")


def domain_blob(domain: Any) -> bytes | None:
    """``domain`` pickled for the workers (call it on a fresh instance: nothing cached yet), or
    None when it does not pickle (a plugin's domain: its work then stays in the server's process)."""
    try:
        return pickle.dumps(domain, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return None


# ----------------------------------------------------------------- in a worker
_WORKER_DOMAINS: OrderedDict = OrderedDict()  # a worker's domains and views, by their blob's digest


def worker_domain(blob: bytes, view: bool = False) -> Any:
    """In a worker: the domain of ``blob`` (or its view), unpickled once (the latest 8 kept)."""
    digest = hashlib.sha256(blob).digest()
    entry = _WORKER_DOMAINS.get(digest)
    if entry is None:
        entry = _WORKER_DOMAINS[digest] = {"domain": pickle.loads(blob)}
        if len(_WORKER_DOMAINS) > 8:
            _WORKER_DOMAINS.popitem(last=False)
    _WORKER_DOMAINS.move_to_end(digest)
    if not view:
        return entry["domain"]
    if "view" not in entry:
        from inquire_opt.teach.views import make_view

        entry["view"] = make_view(entry["domain"])
    return entry["view"]


def _render(blob: bytes, state: Any, controls: Any) -> tuple[bytes, str]:
    """In a worker: the view's own animation of one trajectory (the in-process path's bytes)."""
    return worker_domain(blob, view=True).animation(state, controls)


# ----------------------------------------------------------------- in the server
class Background:
    """The app's worker processes: the ``samples`` lane (``samples_nice`` below the server's
    priority: none by default) and the ``pictures`` lane, ``workers`` each (default: one per core, at most 4)."""

    def __init__(self, workers: int | None = None, *, samples_nice: int = 0) -> None:
        self.samples = WorkerPool("sample-set", workers, nice=samples_nice)
        self.pictures = WorkerPool("picture", workers)

    def start(self) -> None:
        """Start both lanes' workers now (the app's start: its first session does not wait for them)."""
        self.samples.start()
        self.pictures.start()

    def close(self) -> None:
        self.samples.shutdown()
        self.pictures.shutdown()


class PooledAnimations:
    """A view's ``animation(state, controls)`` rendered by the pictures lane: ``install`` puts
    :meth:`animation` (waits for the result) and :meth:`ahead` (starts it, returns at once) on
    the view; the renders are kept as futures (the latest ``keep``), so a picture asked for
    twice, or asked for while it is being rendered, is rendered once."""

    def __init__(self, view: Any, pool: WorkerPool, blob: bytes, keep: int = 96) -> None:
        from inquire_opt.teach.views import _key

        self.view, self.pool, self.blob, self.keep, self._key = view, pool, blob, int(keep), _key
        self._lock = threading.Lock()
        self._renders: OrderedDict[str, Future] = OrderedDict()

    def install(self) -> PooledAnimations:
        self.view.animation, self.view.animation_ahead = self.animation, self.ahead
        return self

    def ahead(
        self, state: Any, controls: Any, *, urgent: bool = False, cancelled: Callable[[], bool] | None = None
    ) -> Future:
        """Start rendering one trajectory's animation (unless it is rendered or on its way)."""
        key = self._key(state, controls)
        with self._lock:
            future = self._renders.get(key)
            if future is not None and (future.cancelled() or (future.done() and future.exception() is not None)):
                future = None  # dropped before it ran, or failed: render it again
            if future is None:
                future = self.pool.submit(_render, self.blob, state, controls, urgent=urgent, cancelled=cancelled)
                self._renders[key] = future
                while len(self._renders) > self.keep:
                    self._renders.popitem(last=False)
            else:
                self._renders.move_to_end(key)
                if urgent:
                    self.pool.hurry(future)
        return future

    def animation(self, state: Any, controls: Any) -> tuple[bytes, str]:
        """(animated WebP bytes, outcome), as the view's own ``animation`` gives them."""
        return self.pool.wait(self.ahead(state, controls, urgent=True), "an animation")
