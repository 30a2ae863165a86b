"""A session's sample sets, drawn ahead of the run: :class:`LazySamples`.

The K sample sets of a run do not depend on the person's answers: set ``k`` is drawn from
query state ``k`` with the seed stream ``(QUERY_SAMPLES, task, run, k)``, exactly as
:func:`~inquire_opt.running.experiment.prepare_run` draws it (:func:`draw_sample_set`).  So
they are drawn ahead, while the person answers: on a second domain instance in a thread of
the server, or, with a worker lane (:class:`~inquire_opt.teach.background.WorkerPool`), in
worker processes on copies of a fresh domain instance, which keeps the lander's rollouts (a
Python loop under the GIL) out of the serving process.  Either way a set is the same draw:
the same domain, state, stream and count.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import BrokenExecutor, Future, ThreadPoolExecutor
from typing import Any

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import TrajectorySet
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import query_states
from inquire_opt.running.seeds import SeedKey, rng_for
from inquire_opt.teach.background import BackgroundError, WorkerPool, domain_blob, worker_domain

__all__ = ["LazySamples", "draw_sample_set"]


def draw_sample_set(domain: Domain, state: Any, n: int, seed: int, task: int, run: int, k: int) -> TrajectorySet:
    """Sample set ``k`` of run ``run`` of task ``task``: ``n`` trajectories from ``state``
    drawn with the stream ``(QUERY_SAMPLES, task, run, k)`` under the root ``seed``."""
    return domain.sample_trajectories(state, n, rng_for(seed, SeedKey.QUERY_SAMPLES, task, run, k))


def _draw_in_worker(blob: bytes, state: Any, n: int, seed: int, task: int, run: int, k: int) -> TrajectorySet:
    return draw_sample_set(worker_domain(blob), state, n, seed, task, run, k)


class LazySamples:
    """The K sample sets of a run, each drawn when the run reaches it (:func:`draw_sample_set`);
    :meth:`prefetch_next` draws the next ones in the background: on ``spare`` (a second domain
    instance) in a thread, or in ``workers`` (a worker lane) on copies of ``spare``."""

    def __init__(
        self,
        config: ExperimentConfig,
        domain: Domain,
        spare: Domain,
        task: int,
        run: int,
        on_wait: Callable[[int], None] = lambda k: None,
        *,
        workers: WorkerPool | None = None,
    ) -> None:
        self.config, self.domain, self.task, self.run = config, domain, task, run
        self.states = query_states(config, domain, task, run)
        blob = domain_blob(spare) if workers is not None else None  # spare is fresh: nothing cached yet
        #: where the sets are drawn: "processes", or "threads" (also when the domain does not pickle)
        self.where = "processes" if blob is not None else "threads"
        self.workers = workers if blob is not None else None
        self._blob = blob or b""
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="inquire-samples") if self.workers is None else None
        self._spare, self._on_wait = spare, on_wait
        self._futures: dict[int, Future] = {}
        self._drawn: dict[int, TrajectorySet] = {}
        self._copies: dict[int, TrajectorySet] = {}  # sets from the workers, as the run will take them
        self._lock = threading.Lock()
        self._next = 0  # the set the run takes next

    def _args(self, k: int) -> tuple:
        return (self.states[k], self.config.n_trajectories, self.config.seed, self.task, self.run, k)

    def _submit(self, k: int, urgent: bool = False) -> Future:
        if self.workers is not None:
            return self.workers.submit(_draw_in_worker, self._blob, *self._args(k), urgent=urgent)
        assert self._pool is not None
        return self._pool.submit(draw_sample_set, self._spare, *self._args(k))

    def _result(self, k: int, future: Future) -> TrajectorySet:
        """The set of ``future`` (waited for): one object per set, whoever asks first (the
        speculation compares sets by identity)."""
        if self.workers is None:
            return future.result()
        what = f"sample set {k + 1} of {len(self.states)}"
        try:
            drawn = self.workers.wait(future, what)
        except BrokenExecutor as exc:  # the lane's errors say what happened and what to do
            raise BackgroundError(f"{what}: {exc}") from exc
        with self._lock:
            if k in self._drawn:  # the run took it meanwhile
                return self._drawn[k]
            if k not in self._copies:  # a copy came back: it holds the run's own state object, as in-process
                self._copies[k] = dataclasses.replace(drawn, state=self.states[k])
            return self._copies[k]

    def __len__(self) -> int:
        return len(self.states)

    def __getitem__(self, k: int) -> TrajectorySet:
        """Sample set ``k``: the one drawn in the background, else drawn now (each once)."""
        if not 0 <= k < len(self.states):
            raise IndexError(k)
        done = self._drawn
        if k not in done:
            self._next = k + 1
            future = self._futures.pop(k, None)
            if self.workers is not None and not self.workers.warm and (future is None or future.cancel()):
                # the workers are still starting (the app just started): drawn here, as the thread path
                # does, rather than after their start
                self._on_wait(k)
                drawn = draw_sample_set(self.domain, *self._args(k))
            elif future is None:
                self._on_wait(k)
                if self.workers is None:
                    drawn = draw_sample_set(self.domain, *self._args(k))
                else:  # in a worker all the same: the rollouts stay out of the server's process
                    drawn = self._result(k, self._submit(k, urgent=True))
            else:
                if not future.done():
                    self._on_wait(k)
                drawn = self._result(k, future)
            with self._lock:
                done[k] = drawn
                self._copies.pop(k, None)
            done.pop(k - 2, None)  # keep the latest two (a batch may look back one set)
            if k == len(self.states) - 1:
                self.close()
        return done[k]

    def peek(self, k: int, cancelled: Callable[[], bool] = lambda: False) -> TrajectorySet | None:
        """Sample set ``k`` if it is drawn or being drawn in the background (waiting for it
        until ``cancelled()``), without taking it; None otherwise."""
        if k in self._drawn:
            return self._drawn[k]
        future = self._futures.get(k)
        while future is not None:
            try:
                future.result(timeout=0.05)
                return self._result(k, future)
            except TimeoutError:
                if cancelled():
                    return None
            except Exception:  # cancelled, or its drawing failed (the ordinary path reports it)
                return None
        return self._drawn.get(k)

    def __iter__(self) -> Iterator[TrajectorySet]:
        for k in range(len(self.states)):
            yield self[k]

    def prefetch_next(self, ahead: int = 1) -> None:
        """Start drawing the next ``ahead`` sample sets in the background, in order (called
        while the person answers; the sets do not depend on the answers, so a slow domain's
        drawing, the lander's rollouts, runs ahead of a person who answers fast)."""
        k = self._next
        for j in range(k, min(k + ahead, len(self.states))):
            if j not in self._futures and j not in self._drawn:
                self._futures[j] = self._submit(j)

    def close(self) -> None:
        """Drop the sets still queued (the run ended or stopped; one being drawn finishes)."""
        for future in self._futures.values():
            future.cancel()
        if self._pool is not None:
            self._pool.shutdown(wait=False)
