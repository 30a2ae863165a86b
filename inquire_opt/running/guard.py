"""One wrapper that names a failing plugin: a domain or a teacher checked at every call of a run.

A run calls a domain's and a teacher's methods thousands of times; a plugin that returns the
wrong thing (features of another dimension, too few trajectories, ``None``, NaN distances, an
answer the query cannot take) or raises would otherwise surface as a traceback far from its
cause, or not at all (a NaN distance is silently used).  :func:`guard_domain` and
:func:`guard_teacher` wrap the plugin so that each such case is one :class:`PluginError` line
that names the plugin, the method and what was wrong:

    domain 'mylab:Toy' sample_trajectories(state, n=8): returned 7 trajectories, expected 8

Errors of the library's own (:class:`~inquire_opt.errors.InquireError`, for example a
:class:`~inquire_opt.errors.ConfigurationError` a domain raises on purpose) keep their class, with
the plugin and the method put before their message; interrupts pass unchanged.  The wrappers change no value: what the plugin returns is passed on as it is, so the
records of a guarded run are those of an unguarded one.  Weight solvers are checked by
:class:`~inquire_opt.learning.weight_solvers.WeightSolver` itself (every ``fit``).
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import SKIP, Query, Trajectory, TrajectorySet
from inquire_opt.errors import InquireError, PluginError

__all__ = ["GuardedDomain", "GuardedTeacher", "guard_domain", "guard_teacher", "query_fingerprint"]

#: the methods of a domain whose results are checked
_CHECKED = (
    "random_weights",
    "sample_trajectories",
    "optimal_trajectory",
    "least_optimal_trajectory",
    "distance",
    "neighbours",
)


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _named(exc: InquireError, prefix: str) -> BaseException:
    """``exc`` again, of its own class, with ``prefix`` (the plugin and the method) before its message
    (``exc`` itself when its class cannot be rebuilt from a message, or a guard named its plugin already)."""
    if isinstance(exc, PluginError):  # named by the guard of the plugin that failed (a domain the teacher called)
        return exc
    try:
        return type(exc)(_one_line(prefix + str(exc)))
    except Exception:  # noqa: BLE001 - an error class with another signature
        return exc


def _row(x: np.ndarray) -> str:
    return np.array2string(np.asarray(x), precision=4, threshold=8, max_line_width=10**6)


def _what(value: Any) -> str:
    return "None" if value is None else f"a {type(value).__name__}"


class GuardedDomain(Domain):
    """``inner`` with every call of :data:`_CHECKED` checked (see the module).  Every other
    attribute is ``inner``'s own; ``label`` names the plugin in messages (its configured name)."""

    def __init__(self, inner: Domain, label: str | None = None) -> None:
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_label", label or getattr(inner, "name", type(inner).__name__))
        d = getattr(inner, "dim", None)
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 1:
            raise self._fail("dim", f"is {d!r}, expected a positive integer (the feature dimension)")

    # ------------------------------------------------------------------ delegation
    def __getattr__(self, name: str) -> Any:
        if name in ("_inner", "_label"):  # not yet set (unpickling): never recurse
            raise AttributeError(name)
        return getattr(self._inner, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._inner, name, value)

    def __reduce__(self):
        return (GuardedDomain, (self._inner, self._label))

    def __repr__(self) -> str:
        return repr(self._inner)

    @property
    def inner(self) -> Domain:
        """The wrapped domain."""
        return self._inner

    def _fail(self, method: str, detail: str) -> PluginError:
        return PluginError(_one_line(f"domain {self._label!r} {method}: {detail}"))

    def _call(self, method: str, shown: str, *args: Any, **kwargs: Any) -> Any:
        try:
            return getattr(self._inner, method)(*args, **kwargs)
        except InquireError as exc:  # the library's own error, of its own class, with the plugin named
            raise _named(exc, f"domain {self._label!r} {method}({shown}): ") from exc
        except Exception as exc:  # noqa: BLE001 - any failure inside the plugin, named
            raise self._fail(f"{method}({shown})", f"raised {type(exc).__name__}: {exc}") from exc

    def _dim(self) -> int:
        return int(self._inner.dim)

    def _trajectory(self, method: str, out: Any) -> Trajectory:
        if not isinstance(out, Trajectory):
            raise self._fail(method, f"returned {_what(out)}, expected a Trajectory")
        d = self._dim()
        if out.phi.shape != (d,):
            raise self._fail(method, f"returned features of shape {out.phi.shape}, expected ({d},) (dim = {d})")
        if not np.all(np.isfinite(out.phi)):
            raise self._fail(method, f"returned non-finite features {_row(out.phi)}")
        return out

    def _trajectory_set(self, method: str, out: Any, n: int) -> TrajectorySet:
        if not isinstance(out, TrajectorySet):
            raise self._fail(method, f"returned {_what(out)}, expected a TrajectorySet")
        d = self._dim()
        if out.phi.ndim != 2 or out.phi.shape[1] != d:
            raise self._fail(method, f"returned features of shape {out.phi.shape}, expected ({n}, {d}) (dim = {d})")
        if len(out) != n:
            raise self._fail(method, f"returned {len(out)} trajectories, expected {n}")
        if not np.all(np.isfinite(out.phi)):
            rows = np.flatnonzero(~np.all(np.isfinite(out.phi), axis=1))
            raise self._fail(
                method, f"returned non-finite features in {rows.size} of {n} trajectories (first: row {rows[0]})"
            )
        return out

    # ------------------------------------------------------------------ the checked methods
    def random_weights(self, rng: np.random.Generator) -> np.ndarray:
        out = self._call("random_weights", "rng", rng)
        d = self._dim()
        if not isinstance(out, np.ndarray):
            raise self._fail("random_weights", f"returned {_what(out)}, expected an array of shape ({d},)")
        if out.shape != (d,) or not np.all(np.isfinite(out)) or abs(float(np.linalg.norm(out)) - 1.0) > 1e-6:
            raise self._fail(
                "random_weights",
                f"returned shape {out.shape} with norm {np.linalg.norm(out):.6g}, "
                f"expected a finite unit vector of shape ({d},)",
            )
        return out

    def random_state(self, rng: np.random.Generator) -> Any:
        return self._call("random_state", "rng", rng)

    def sample_trajectories(self, state: Any, n: int, rng: np.random.Generator) -> TrajectorySet:
        method = f"sample_trajectories(state, n={n})"
        out = self._trajectory_set(method, self._call("sample_trajectories", f"state, n={n}", state, n, rng), int(n))
        if n >= 2 and np.all(out.phi == out.phi[0]):
            raise self._fail(
                method,
                f"returned {n} trajectories with the same features {_row(out.phi[0])} "
                "(constant features: no query can tell weights apart)",
            )
        return out

    def optimal_trajectory(self, state: Any, w: np.ndarray, rng: np.random.Generator) -> Trajectory:
        return self._trajectory("optimal_trajectory", self._call("optimal_trajectory", "state, w", state, w, rng))

    def least_optimal_trajectory(self, state: Any, w: np.ndarray, rng: np.random.Generator) -> Trajectory:
        out = self._call("least_optimal_trajectory", "state, w", state, w, rng)
        return self._trajectory("least_optimal_trajectory", out)

    def distance(self, trajectories: TrajectorySet, reference: Trajectory) -> np.ndarray:
        out = self._call("distance", "trajectories, reference", trajectories, reference)
        n = len(trajectories) if isinstance(trajectories, TrajectorySet) else None
        if not isinstance(out, np.ndarray) or out.dtype.kind not in "fiu":
            raise self._fail("distance", f"returned {_what(out)}, expected an array of {n} distances")
        if n is not None and out.shape != (n,):
            raise self._fail("distance", f"returned shape {out.shape}, expected ({n},)")
        bad = ~np.isfinite(out) | (out < 0) if out.dtype.kind == "f" else out < 0
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise self._fail(
                "distance",
                f"returned {int(bad.sum())} distance(s) that are NaN, infinite or negative "
                f"(first: {float(out[i])!r} at row {i}); distances are finite and >= 0",
            )
        return out

    def neighbours(
        self, trajectory: Trajectory, n: int, rng: np.random.Generator, *, scale: float = 0.1
    ) -> TrajectorySet:
        out = self._call("neighbours", f"trajectory, n={n}", trajectory, n, rng, scale=scale)
        return self._trajectory_set(f"neighbours(trajectory, n={n})", out, int(n))


# Domain's own attributes (has_state, name, interactions, check_weights, ...) would shadow the
# wrapped domain's: each is read from the wrapped domain instead.
def _forward(name: str) -> property:
    return property(lambda self: getattr(self._inner, name))


for _name in list(vars(Domain)):
    if not _name.startswith("_") and _name not in _CHECKED and _name not in ("random_state", "inner"):
        setattr(GuardedDomain, _name, _forward(_name))
GuardedDomain.__abstractmethods__ = frozenset()


def guard_domain(domain: Domain, label: str | None = None) -> Domain:
    """``domain`` wrapped in a :class:`GuardedDomain` (itself if already wrapped)."""
    if isinstance(domain, GuardedDomain):
        return domain
    return GuardedDomain(domain, label)


# ---------------------------------------------------------------------------- teachers
def query_fingerprint(query: Query) -> str:
    """A hash of what a query shows (its type, index, state and every shown feature), to tell
    whether a teacher changed the query it was asked."""
    h = hashlib.sha256()
    h.update(repr((query.interaction, query.index)).encode())
    h.update(repr(query.state).encode())
    for part in (query.trajectories, query.samples):
        if part is not None:
            h.update(np.ascontiguousarray(part.phi).tobytes())
    return h.hexdigest()


class GuardedTeacher:
    """A teacher whose every answer is checked: it must not raise (but for the library's own
    errors), must be an answer the query's type accepts (or SKIP; a trajectory of the domain's
    dimension with finite features), and the query must be as it was asked."""

    def __init__(self, inner: Any, label: str | None = None) -> None:
        self._inner = inner
        self._label = label or getattr(inner, "name", type(inner).__name__)

    def __getattr__(self, name: str) -> Any:
        if name in ("_inner", "_label"):
            raise AttributeError(name)
        return getattr(self._inner, name)

    def __reduce__(self):
        return (GuardedTeacher, (self._inner, self._label))

    def _fail(self, query: Query, detail: str) -> PluginError:
        return PluginError(_one_line(f"teacher {self._label!r} answer() to a {query.interaction} query: {detail}"))

    def answer(self, query: Query, rng: np.random.Generator) -> Any:
        before = query_fingerprint(query)
        try:
            answer = self._inner.answer(query, rng)
        except InquireError as exc:
            raise _named(exc, f"teacher {self._label!r} answer() to a {query.interaction} query: ") from exc
        except Exception as exc:  # noqa: BLE001
            raise self._fail(query, f"raised {type(exc).__name__}: {exc}") from exc
        if query_fingerprint(query) != before:
            raise self._fail(
                query,
                "changed the query it was asked (its index, state or shown trajectories); "
                "a teacher must leave the query as it is",
            )
        if answer is SKIP:
            return answer
        if isinstance(answer, Trajectory):
            d = query.trajectories.dim
            if answer.phi.shape != (d,) or not np.all(np.isfinite(answer.phi)):
                raise self._fail(
                    query,
                    f"returned a trajectory with features of shape {answer.phi.shape}, expected "
                    f"finite features of shape ({d},)",
                )
        try:
            query.kind.choice_of_answer(query, answer)
        except InquireError as exc:
            raise self._fail(query, f"returned {answer!r:.60}, which the query does not accept: {exc}") from None
        except Exception as exc:  # noqa: BLE001
            raise self._fail(
                query, f"returned {answer!r:.60}, which the query does not accept ({type(exc).__name__}: {exc})"
            ) from None
        return answer


def guard_teacher(teacher: Any, label: str | None = None) -> GuardedTeacher:
    """``teacher`` wrapped in a :class:`GuardedTeacher` (itself if already wrapped)."""
    return teacher if isinstance(teacher, GuardedTeacher) else GuardedTeacher(teacher, label)
