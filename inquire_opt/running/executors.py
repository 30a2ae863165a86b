"""Executors: where a campaign's calls run.

``serial`` runs them in this process; ``local`` in joblib's loky worker
processes on this machine (one BLAS thread each); ``ray`` as Ray tasks on a
local Ray instance or the cluster at ``RAY_ADDRESS``.  Each yields
``(index, result)`` as calls complete, so the driver can save results as they come.

:func:`terminate_as_interrupt` makes SIGTERM end the work like Ctrl-C does
(``KeyboardInterrupt`` in the main thread), so a terminated run takes the same
way out: finished work saved, the folder marked interrupted.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from typing import Any, Callable, Iterator, Sequence

from inquire_opt.errors import ConfigurationError

__all__ = ["BACKENDS", "Executor", "make_executor", "terminate_as_interrupt"]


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

    def close(self) -> None:
        pass


class _JoblibExecutor(Executor):
    """joblib's loky worker processes on this machine (one BLAS thread each)."""

    def __init__(self, workers: int) -> None:
        import joblib

        self.parallelism = int(workers)
        self._parallel = joblib.Parallel(
            n_jobs=workers, backend="loky", return_as="generator_unordered", inner_max_num_threads=1
        )

    def map_unordered(self, calls):
        import joblib

        if calls:
            yield from self._parallel(joblib.delayed(_indexed)(i, f, args) for i, (f, args) in enumerate(calls))


class _RayExecutor(Executor):
    """Ray tasks (a local instance of ``workers`` CPUs, or the cluster at ``RAY_ADDRESS``).
    Arguments shared by several calls (a run's sample sets) go to the object store once."""

    def __init__(self, workers: int) -> None:
        try:
            import ray
        except ImportError:
            raise ConfigurationError('the ray backend needs Ray: pip install "inquire-opt[ray]" (or pip install ray)') from None
        self.ray = ray
        self._started = False
        if not ray.is_initialized():
            address = os.environ.get("RAY_ADDRESS")
            ray.init(
                address=address,
                num_cpus=None if address else workers,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": {"OPENBLAS_NUM_THREADS": "1"}},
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

    def close(self) -> None:
        if self._started:
            self.ray.shutdown()


def make_executor(backend: str, workers: int) -> Executor:
    if backend not in BACKENDS:
        raise ConfigurationError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "serial":
        return Executor()
    if backend == "ray":
        return _RayExecutor(workers)
    return _JoblibExecutor(workers)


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
