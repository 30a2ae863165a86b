"""Executors: where a campaign's calls run.

``serial`` runs them in this process; ``local`` in loky worker processes on
this machine (joblib's process pool, one BLAS thread each, at most one per core:
:func:`cap_workers`); ``ray`` as Ray tasks on a local Ray instance or the cluster
at ``RAY_ADDRESS``.  Each yields ``(index, result)`` as calls complete, so the
driver can save results as they come.  :func:`check_backend` refuses a backend
whose package is missing before anything is written.

Signals: the driver alone handles Ctrl-C.  A local worker ignores SIGINT (a Ctrl-C
reaches the whole process group; the driver stops the workers) and ends itself
when its driver is gone (a SIGKILL of the driver leaves no worker running).
:func:`terminate_as_interrupt` makes SIGTERM end the work like Ctrl-C does
(``KeyboardInterrupt`` in the main thread), so a terminated run takes the same
way out: finished work saved, the folder marked interrupted; while that is saved,
:func:`interrupts_ignored` keeps a second signal from breaking it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from inquire_opt.errors import ConfigurationError

__all__ = [
    "BACKENDS",
    "Executor",
    "make_executor",
    "terminate_as_interrupt",
    "interrupts_ignored",
    "cap_workers",
    "check_backend",
    "usable_cores",
]


@contextlib.contextmanager
def interrupts_ignored() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM are ignored (the handlers are restored after):
    the clean-up after a first interrupt is not broken by a second.  Outside the main
    thread the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in previous:
        signal.signal(s, signal.SIG_IGN)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity, else the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def cap_workers(workers: int, backend: str = "local") -> tuple[int, str | None]:
    """``(workers to start, a note or None)``: local workers are capped at :func:`usable_cores`
    (more processes than cores only share them); other backends are left as asked."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigurationError(f"--workers must be >= 1, got {workers}")
    cores = usable_cores()
    if backend == "local" and workers > cores:
        return cores, f"--workers {workers} capped at {cores}, the cores this machine has for the campaign"
    return workers, None


def check_backend(backend: str) -> None:
    """Refuse an unknown backend, or one whose package is not installed, before anything is written."""
    import importlib.util

    if backend not in BACKENDS:
        raise ConfigurationError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "ray":
        try:
            found = importlib.util.find_spec("ray") is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise ConfigurationError('the ray backend needs Ray: pip install "inquire-opt[ray]" (or pip install ray)')


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises ``KeyboardInterrupt`` in the main thread (as
    SIGINT does); the previous SIGTERM handler is restored afterwards.  Outside the
    main thread (where handlers cannot be installed) the block runs unchanged."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt(f"terminated by signal {signal.Signals(signum).name}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


BACKENDS = ("local", "ray", "serial")


class Executor:
    """Runs calls ``f(*args)`` and yields ``(index, result)`` as they complete;
    ``parallelism`` calls at a time."""

    parallelism = 1

    def map_unordered(self, calls: Sequence[tuple[Callable, tuple]]) -> Iterator[tuple[int, Any]]:
        for i, (f, args) in enumerate(calls):
            yield i, f(*args)

    def close(self, kill: bool = False) -> None:
        """Release the workers: after the calls finish, or at once with ``kill`` (an interrupt or an error)."""


class _LokyExecutor(Executor):
    """loky worker processes on this machine (joblib's process pool; one BLAS thread each),
    started with :func:`_worker_start`; :meth:`close` (or an interrupt) stops them."""

    def __init__(self, workers: int) -> None:
        from joblib.externals.loky import ProcessPoolExecutor

        self.parallelism = min(int(workers), usable_cores())
        threads = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
        self._pool = ProcessPoolExecutor(
            max_workers=self.parallelism, initializer=_worker_start, initargs=(os.getpid(),), env=threads
        )

    def map_unordered(self, calls):
        """Calls in their order, at most two per worker queued at a time (as joblib dispatches)."""
        from concurrent.futures import FIRST_COMPLETED, wait

        todo = iter(enumerate(calls))
        pending: set = set()
        try:
            while True:
                for i, (f, args) in todo:
                    pending.add(self._pool.submit(_indexed, i, f, args))
                    if len(pending) >= 2 * self.parallelism:
                        break
                if not pending:
                    return
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    yield future.result()
        except BaseException:  # an interrupt or a failed call: stop the workers (loky fails the pending calls)
            self.close(kill=True)
            raise

    def close(self, kill: bool = False) -> None:
        if self._pool is not None:
            pool, self._pool = self._pool, None
            with interrupts_ignored(), _quiet_pool_manager(kill):
                pool.shutdown(wait=True, kill_workers=kill)


@contextlib.contextmanager
def _quiet_pool_manager(quiet: bool) -> Iterator[None]:
    """While a pool is killed, its manager thread's bookkeeping errors (loky races with the pending
    calls it fails) are not printed: the pool and its calls are being dropped on purpose."""
    if not quiet:
        yield
        return
    previous = threading.excepthook

    def hook(args) -> None:
        if args.thread is not None and args.thread.name == "ExecutorManagerThread":
            return
        previous(args)

    threading.excepthook = hook
    try:
        yield
    finally:
        threading.excepthook = previous


def _worker_start(driver: int) -> None:
    """A local worker's start: Ctrl-C is the driver's to handle, and the worker ends when its
    driver is gone (reparented: the driver was killed)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while True:
            if os.getppid() != driver:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, name="inquire-opt-driver-watch", daemon=True).start()


def _ray_env_vars() -> dict[str, str]:
    """The environment of Ray's workers: one BLAS thread each, and on ``PYTHONPATH`` the
    folders ``--plugin`` found plugin modules in (Ray's workers do not inherit ``sys.path``)."""
    from inquire_opt.registry import added_plugin_paths

    env = {"OPENBLAS_NUM_THREADS": "1"}
    if added_plugin_paths():
        given = os.environ.get("PYTHONPATH", "")
        env["PYTHONPATH"] = os.pathsep.join([*added_plugin_paths(), *([given] if given else [])])
    return env


class _RayExecutor(Executor):
    """Ray tasks (a local instance of ``workers`` CPUs, or the cluster at ``RAY_ADDRESS``).
    Arguments shared by several calls (a run's sample sets) go to the object store once."""

    def __init__(self, workers: int) -> None:
        try:
            import ray
        except ImportError:
            raise ConfigurationError(
                'the ray backend needs Ray: pip install "inquire-opt[ray]" (or pip install ray)'
            ) from None
        self.ray = ray
        self._started = False
        if not ray.is_initialized():
            address = os.environ.get("RAY_ADDRESS")
            ray.init(
                address=address,
                num_cpus=None if address else workers,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": _ray_env_vars()},
            )
            self._started = True
        self._remote = ray.remote(num_cpus=1)(_indexed)
        # a task takes one CPU: as many run at once as the instance (or cluster) has CPUs
        self.parallelism = max(1, int(ray.cluster_resources().get("CPU", workers)))

    def map_unordered(self, calls):
        ray = self.ray
        uses: dict[int, int] = {}
        for _, args in calls:
            for a in args:
                uses[id(a)] = uses.get(id(a), 0) + 1
        stored: dict[int, Any] = {}

        def put(x):
            if uses[id(x)] > 1 and not isinstance(x, (str, int, float)):  # shared: one copy in the object store
                ref = stored.get(id(x))
                if ref is None:
                    ref = stored[id(x)] = ray.put(x)
                return ref
            return x

        pending = [self._remote.remote(i, f, tuple(put(a) for a in args)) for i, (f, args) in enumerate(calls)]
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                yield ray.get(ready[0])
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def close(self, kill: bool = False) -> None:
        if self._started:
            self._started = False
            self.ray.shutdown()


def make_executor(backend: str, workers: int) -> Executor:
    check_backend(backend)
    if backend == "serial":
        return Executor()
    if backend == "ray":
        return _RayExecutor(workers)
    return _LokyExecutor(workers)


def _indexed(i: int, f: Callable, args: tuple) -> tuple[int, Any]:
    return i, f(*(_resolve(a) for a in args))


def _resolve(x: Any) -> Any:
    # Ray passes nested object references unresolved: fetch them in the worker
    ray = _loaded_ray()
    if ray is not None and isinstance(x, ray.ObjectRef):
        return ray.get(x)
    return x


def _loaded_ray():
    """The ray module if this process has imported it (an object reference can only
    come from Ray, so a process without Ray has none)."""
    import sys

    return sys.modules.get("ray")
