"""Trajectory-optimisation helpers shared by the domains.

- :func:`bump`: the bounded, smooth "closeness" feature ``exp(eps - sqrt(z^2 + eps^2))``
  in (0, 1], equal to 1 at ``z = 0``; with ``eps -> 0`` it is the reference
  implementation's ``exp(-|z|)``.  The smoothing makes it twice differentiable,
  so IPOPT optimises the *same* function the rollouts report, not a surrogate.
- :data:`IPOPT_OK`: the IPOPT return statuses accepted as a solution.
- :func:`solve_ipopt`: one CasADi ``nlpsol`` call that lets an interrupt through
  (the IPOPT weight solver and the domains' optimisers all solve through it).
- :func:`cross_entropy`: the cross-entropy method for box-bounded controls,
  for simulators without useful gradients (Box2D works in float32).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from inquire_opt.errors import ConfigurationError

__all__ = ["bump", "IPOPT_OK", "IPOPT_STOP", "CemResult", "cross_entropy", "ipopt_options", "solve_ipopt"]

#: IPOPT return statuses that count as a solved trajectory problem
IPOPT_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: IPOPT's status when its iteration callback asked it to stop: CasADi's answer to an interrupt
IPOPT_STOP = "User_Requested_Stop"
#: signals whose Python handlers CasADi runs (and swallows what they raise) inside a solve
_WATCHED = (signal.SIGINT, signal.SIGTERM)


class _HandlerWatch:
    """Notes what the Python signal handlers raise while native code runs.

    CasADi runs the handlers of pending signals (``PyErr_CheckSignals``) inside
    IPOPT's callbacks, turns the ``KeyboardInterrupt`` they raise into its own
    ``KeyboardInterruptException``, ends the solve with status
    ``NonIpopt_Exception_Thrown`` (or ``User_Requested_Stop``) and returns
    normally: the interrupt is gone.  While the watch is active every callable
    handler of :data:`_WATCHED` is wrapped to remember the exception it raises,
    so the caller can raise it again.  Handlers can only be replaced in the
    main thread; elsewhere nothing is wrapped (and Python runs no handlers)."""

    def __enter__(self) -> _HandlerWatch:
        self.raised: list[BaseException] = []
        self._saved: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in _WATCHED:
                old = signal.getsignal(sig)
                if callable(old):
                    self._saved[sig] = old
                    signal.signal(sig, self._wrap(old))
        return self

    def _wrap(self, old: Callable) -> Callable:
        def handler(signum, frame):
            try:
                old(signum, frame)
            except BaseException as exc:
                self.raised.append(exc)
                raise

        return handler

    def __exit__(self, *exc_info) -> None:
        for sig, old in self._saved.items():
            signal.signal(sig, old)


def solve_ipopt(solver, **inputs) -> tuple[Any, str]:
    """``solver(**inputs)`` for a CasADi ``nlpsol`` built with ``error_on_fail=False``,
    and IPOPT's return status: ``(solution, status)``.

    An interrupt during the solve is not a failed solve: whatever a signal handler
    raised inside it (``KeyboardInterrupt`` for SIGINT, or for SIGTERM under
    :func:`inquire_opt.running.executors.terminate_as_interrupt`) is raised again
    here, and a ``User_Requested_Stop`` status is a ``KeyboardInterrupt`` too.  That
    holds also when the signal lands outside IPOPT's iterations, where CasADi turns
    the handler's exception into a ``RuntimeError``."""
    with _HandlerWatch() as watch:
        try:
            solution = solver(**inputs)
        except RuntimeError as error:  # CasADi wraps what a handler raised outside IPOPT's loop
            if watch.raised:
                raise watch.raised[0] from error
            raise
    status = str(solver.stats().get("return_status", "unknown"))
    if watch.raised:
        raise watch.raised[0]
    if status == IPOPT_STOP:
        raise KeyboardInterrupt(f"IPOPT stopped at the user's request ({IPOPT_STOP})")
    return solution, status


def bump(z, eps: float, exp=np.exp, sqrt=np.sqrt):
    """``exp(eps - sqrt(z^2 + eps^2))`` elementwise, in (0, 1].

    Pass ``exp``/``sqrt`` from CasADi to build the symbolic version."""
    return exp(eps - sqrt(z * z + eps * eps))


def ipopt_options(tol: float = 1e-8, max_iter: int = 300, **extra) -> dict:
    """CasADi ``nlpsol`` options for a silent IPOPT that reports failure by status."""
    return {
        "print_time": False,
        "error_on_fail": False,
        "ipopt": {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter, **extra},
    }


@dataclass(frozen=True)
class CemResult:
    """Best controls found, their score, the number of objective evaluations."""

    controls: np.ndarray
    score: float
    evaluations: int


def cross_entropy(
    score: Callable[[np.ndarray], np.ndarray],
    means: np.ndarray,
    *,
    lower: float,
    upper: float,
    rng: np.random.Generator,
    iterations: int = 4,
    population: int = 32,
    elites: int = 6,
    init_std: float = 0.5,
    min_std: float = 0.02,
    smoothing: float = 0.2,
    incumbent: tuple[np.ndarray, float] | None = None,
) -> CemResult:
    """Maximise ``score`` over controls in the box ``[lower, upper]`` by the cross-entropy method.

    ``score`` maps a batch (P, *shape) of controls to scores (P,).  ``means``
    (S, *shape) are S starts; the population of each iteration is split
    evenly over the S Gaussians (at least 2 each) and every Gaussian is refit
    to its own elites (``new = smoothing * old + (1 - smoothing) * elite
    statistics``), so a start cannot be swamped by another.  Samples are
    clipped to the box.  The best evaluated point over all iterations is
    returned (``incumbent``, an already evaluated (controls, score), competes
    too), so the result is never worse than the best start that was scored.
    Budget: ``iterations * population`` evaluations (plus the starts).
    """
    means = np.array(means, dtype=float)
    if means.ndim < 2:
        raise ConfigurationError(f"cross_entropy needs starts shaped (S, ...), got {means.shape}")
    if min(iterations, population, elites) < 1 or elites > population:
        raise ConfigurationError(f"bad CEM budget: {iterations=} {population=} {elites=}")
    s = means.shape[0]
    per = max(2, population // s)
    k = max(1, min(elites, per // 2))
    stds = np.full_like(means, init_std)
    starts_score = np.asarray(score(np.clip(means, lower, upper)), dtype=float)
    best_i = int(np.argmax(starts_score))
    best_u, best_s = np.clip(means[best_i], lower, upper), float(starts_score[best_i])
    if incumbent is not None and incumbent[1] > best_s:
        best_u, best_s = np.asarray(incumbent[0], dtype=float), float(incumbent[1])
    evals = s
    for _ in range(iterations):
        noise = rng.standard_normal((s, per) + means.shape[1:])
        cand = np.clip(means[:, None] + stds[:, None] * noise, lower, upper)
        flat = cand.reshape((s * per,) + means.shape[1:])
        sc = np.asarray(score(flat), dtype=float).reshape(s, per)
        evals += s * per
        i = np.unravel_index(int(np.argmax(sc)), sc.shape)
        if sc[i] > best_s:
            best_u, best_s = cand[i].copy(), float(sc[i])
        order = np.argsort(-sc, axis=1)[:, :k]
        elite = np.take_along_axis(cand, order.reshape(order.shape + (1,) * (cand.ndim - 2)), axis=1)
        means = smoothing * means + (1 - smoothing) * elite.mean(axis=1)
        stds = np.maximum(smoothing * stds + (1 - smoothing) * elite.std(axis=1), min_std)
    return CemResult(best_u, best_s, evals)
