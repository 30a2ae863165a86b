"""One lane of worker processes for the study app: a queue of urgent and ordinary jobs.

A :class:`WorkerPool` spawns its processes once (all at once, with ``OPENBLAS_NUM_THREADS=1`` in
their environment: the spawn start method, so no thread of the server is forked) and hands a
worker one job at a time, so a job somebody waits for (``urgent``) goes before the work ahead,
and work no longer wanted (its ``cancelled()``) is never started.  A worker that dies, or a
lane shut down, fails the jobs it held with a :class:`BackgroundError` that says so (never a
wait without end); the lane then starts new workers for the next job.  A worker ends when the
server does, however the server ends, and leaves Ctrl-C to the server.

What the study app runs in its lanes is :mod:`inquire_opt.teach.background`'s.
"""

from __future__ import annotations

import functools
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any

from inquire_opt.errors import InquireError

__all__ = ["WorkerPool", "BackgroundError", "worker_count", "WAIT_LIMIT"]

#: seconds a result is waited for at most (a worker that neither answers nor dies)
WAIT_LIMIT = 600.0
#: what the error of a failed worker advises
_ADVICE = (
    "the session's answers are saved: reload the page or restart the server; "
    "create_app(..., background='threads') keeps this work in the server's process"
)


class BackgroundError(InquireError, RuntimeError):
    """A background worker process failed (it died, or the app shut its workers down)."""


def worker_count() -> int:
    """Workers per lane: one per core, at least 1, at most 4."""
    return max(1, min(4, os.cpu_count() or 1))


# ----------------------------------------------------------------- in a worker
_ENV_LOCK = threading.Lock()  # the server's environment is changed while workers spawn


def _worker_start(nice: int, server: int) -> None:
    """A worker's initializer: its priority (``nice`` below the server's); Ctrl-C is
    the server's to handle (it stops the workers); and the worker ends when the server does,
    however it ends (killed, its workers' queues never close: they would wait for ever)."""
    if nice:
        try:
            os.nice(nice)
        except OSError:  # not allowed here: the same priority as the server
            pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the server's pid as it spawned the worker: one killed before this runs is gone already
    threading.Thread(target=_end_with, args=(server,), name="inquire-orphan-watch", daemon=True).start()


def _end_with(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(0)  # the server is gone: nobody waits for this worker's results


def _warm() -> int:
    """Start-up job: import what the jobs need (a domain's own modules come with its first job)."""
    import inquire_opt.teach.views  # noqa: F401  (NumPy, the library, the views)

    return os.getpid()


# ----------------------------------------------------------------- in the server
@dataclass(eq=False)
class _Job:
    future: Future
    fn: Callable
    args: tuple
    cancelled: Callable[[], bool] | None
    executor: ProcessPoolExecutor | None = None  # the one it ran on


class WorkerPool:
    """One lane: ``workers`` processes (spawned on first use), a queue of urgent and ordinary
    jobs, at most one job per worker handed over at a time."""

    def __init__(self, name: str, workers: int | None = None, *, nice: int = 0) -> None:
        self.name, self.workers, self.nice = name, int(workers or worker_count()), int(nice)
        if self.workers < 1:
            raise ValueError(f"a worker pool needs at least one worker, got {workers}")
        self._lock = threading.Lock()
        self._executor: ProcessPoolExecutor | None = None
        self._urgent: deque[_Job] = deque()
        self._ordinary: deque[_Job] = deque()
        self._jobs: dict[Future, _Job] = {}  # queued, by their future
        self._running = 0
        self._closed = False
        self.started = 0  # executors started (1 unless a worker died)
        self.warm = False  # a worker of the current executor has started (imported the library)

    # ------------------------------------------------------------ jobs
    def submit(
        self, fn: Callable, *args: Any, urgent: bool = False, cancelled: Callable[[], bool] | None = None
    ) -> Future:
        """Run ``fn(*args)`` (a module-level function; its arguments pickle) in a worker; its
        future.  ``urgent``: before the ordinary jobs; ``cancelled()``: checked before it starts
        (True: the job is dropped, its future cancelled)."""
        future: Future = Future()
        job = _Job(future, fn, args, cancelled)
        with self._lock:
            if self._closed:
                raise BackgroundError(f"the {self.name} workers are shut down (the app is stopping)")
            (self._urgent if urgent else self._ordinary).append(job)
            self._jobs[future] = job
        self._dispatch()
        return future

    def hurry(self, future: Future) -> None:
        """A queued job is now awaited: move it to the urgent jobs and keep it (no ``cancelled``)."""
        with self._lock:
            job = self._jobs.get(future)
            if job is None:  # running or done
                return
            job.cancelled = None
            try:
                self._ordinary.remove(job)
            except ValueError:
                return  # already urgent
            self._urgent.appendleft(job)

    def _next_job(self) -> _Job | None:
        while self._urgent or self._ordinary:
            job = (self._urgent or self._ordinary).popleft()
            del self._jobs[job.future]
            if job.cancelled is not None and job.cancelled():
                job.future.cancel()
                continue
            if job.future.set_running_or_notify_cancel():
                return job
        return None

    def _dispatch(self) -> None:
        while True:
            with self._lock:
                if self._closed or self._running >= self.workers:
                    return
                executor = self._start()
                if not self.warm:  # handed over once a worker is up (_warmed): queued till then, in order
                    return
                job = self._next_job()
                if job is None:
                    return
                self._running += 1
                job.executor = executor
            try:
                inner = executor.submit(job.fn, *job.args)
            except BrokenProcessPool as exc:  # broken since (a worker died): fail the job, start afresh next time
                self._done(job, None, exc)
                continue
            except Exception as exc:  # replaced meanwhile (another job found it broken), or the job does not pickle
                self._done(job, None, BackgroundError(f"a {self.name} job could not be handed over ({exc}); {_ADVICE}"))
                continue
            inner.add_done_callback(functools.partial(self._finished, job))

    def _finished(self, job: _Job, inner: Future) -> None:
        self._done(job, inner, None)

    def _done(self, job: _Job, inner: Future | None, error: BaseException | None) -> None:
        if error is None and inner is not None:
            if inner.cancelled():
                error = BackgroundError(f"the {self.name} workers were shut down before this job ran")
            else:
                error = inner.exception()
        with self._lock:
            self._running -= 1
            if isinstance(error, BrokenProcessPool) and job.executor is self._executor is not None:
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = None  # the next job starts new workers
        if error is None and inner is not None:
            job.future.set_result(inner.result())
        else:
            job.future.set_exception(self._explained(error))
        self._dispatch()

    def _explained(self, error: BaseException | None) -> BaseException:
        if isinstance(error, BrokenProcessPool) and self._closed:
            return BackgroundError(f"the {self.name} workers were shut down (the app is stopping)")
        if isinstance(error, BrokenProcessPool):
            new = BackgroundError(
                f"a {self.name} worker process stopped before it finished its job ({error}); {_ADVICE}"
            )
            new.__cause__ = error
            return new
        return error if error is not None else BackgroundError(f"a {self.name} job ended without a result")

    def _start(self) -> ProcessPoolExecutor:
        """The executor, its workers all spawned now (under ``self._lock``)."""
        if self._executor is None:
            executor = ProcessPoolExecutor(
                self.workers,
                mp_context=get_context("spawn"),
                initializer=_worker_start,
                initargs=(self.nice, os.getpid()),
            )
            with _ENV_LOCK:
                saved = {key: os.environ.get(key) for key in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
                os.environ.update({key: "1" for key in saved})  # read by a worker's NumPy as it loads
                try:  # one start-up job per worker: none is idle yet, so each spawns its process now
                    warm = [executor.submit(_warm) for _ in range(self.workers)]
                finally:
                    for key, value in saved.items():
                        if value is None:
                            os.environ.pop(key, None)
                        else:
                            os.environ[key] = value
            self._executor, self.started, self.warm = executor, self.started + 1, False
            for f in warm:
                f.add_done_callback(functools.partial(self._warmed, executor))
        return self._executor

    def _warmed(self, executor: ProcessPoolExecutor, future: Future) -> None:
        """A start-up job finished: the queued jobs go to the workers, or, when the workers
        could not start, fail with the reason."""
        if executor is not self._executor or future.cancelled():
            return
        error = future.exception()
        if error is None:
            self.warm = True
            self._dispatch()
            return
        with self._lock:
            if executor is not self._executor:
                return
            executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None  # the next job tries again
            queued = list(self._urgent) + list(self._ordinary)
            self._urgent.clear()
            self._ordinary.clear()
            self._jobs.clear()
        failed = BackgroundError(
            f"the {self.name} workers could not start ({type(error).__name__}: {error}); {_ADVICE}"
        )
        for job in queued:
            if job.future.set_running_or_notify_cancel():
                job.future.set_exception(failed)

    def start(self) -> WorkerPool:
        """Start the workers now (else the first job does)."""
        with self._lock:
            if not self._closed:
                self._start()
        return self

    @property
    def pids(self) -> list[int]:
        """The process ids of the current workers (from the executor's own process table)."""
        executor = self._executor
        return sorted(getattr(executor, "_processes", None) or ()) if executor is not None else []

    def wait(self, future: Future, what: str, timeout: float = WAIT_LIMIT) -> Any:
        """``future``'s result (hurried if still queued), or a :class:`BackgroundError` after ``timeout``."""
        self.hurry(future)
        try:
            return future.result(timeout)
        except CancelledError:
            raise BackgroundError(f"{what}: dropped by the {self.name} workers (the app is stopping)") from None
        except TimeoutError:
            raise BackgroundError(
                f"{what}: no result from the {self.name} workers after {timeout:g} s; {_ADVICE}"
            ) from None

    def shutdown(self) -> None:
        """Drop the queued jobs (their futures cancelled) and stop the workers, a running job
        with them (its future fails with a :class:`BackgroundError`)."""
        with self._lock:
            self._closed = True
            queued = list(self._urgent) + list(self._ordinary)
            self._urgent.clear()
            self._ordinary.clear()
            self._jobs.clear()
            executor, self._executor = self._executor, None
        for job in queued:
            job.future.cancel()
        if executor is not None:
            processes = list(getattr(executor, "_processes", {}).values())  # the executor's own record
            executor.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                if process.is_alive():
                    process.terminate()  # a running job is not waited for: the app is stopping
            executor.shutdown(wait=True)
