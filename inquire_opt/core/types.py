"""Immutable, validated data types of the core: trajectories, queries, feedback, beliefs.

Arrays stored in these objects are copied and marked read-only on construction,
so a value can be shared between agents, teachers and records without anybody
changing it behind another's back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from inquire_opt._arrays import as_features, unit_rows
from inquire_opt._arrays import frozen as _frozen
from inquire_opt._validate import real_array
from inquire_opt.errors import ConfigurationError, InquireError, ShapeError

__all__ = ["Trajectory", "TrajectorySet", "Query", "Feedback", "Belief", "SKIP", "Skip", "as_features", "unit_rows"]


def _features(value: Any, name: str, ndim: int) -> NDArray[np.float64]:
    """Finite real features of ``ndim`` dimensions with at least one feature (d >= 1)."""
    arr = as_features(real_array(name, value), name=name, ndim=ndim)
    if arr.shape[-1] < 1:
        raise ShapeError(f"{name} needs at least one feature (d >= 1), got {arr.shape=}")
    return arr


def _check_index(index: Any) -> None:
    """A query's index: None, a non-negative integer or a tuple of them."""
    items = index if isinstance(index, tuple) else (index,)
    if index is not None and not all(
        isinstance(i, (int, np.integer)) and not isinstance(i, (bool, np.bool_)) and i >= 0 for i in items
    ):
        raise ConfigurationError(
            f"a Query's index is None, a non-negative integer or a tuple of them, got {index!r:.60}; "
            "build queries with InteractionType.make_query"
        )


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One trajectory: its feature vector ``phi`` (d,) and, where the domain has them,
    the start state, the controls and the visited states."""

    phi: NDArray[np.float64]
    state: Any = None
    controls: NDArray[np.float64] | None = None
    states: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "phi", _frozen(_features(self.phi, "Trajectory.phi", 1)))
        if self.controls is not None:
            object.__setattr__(self, "controls", _frozen(self.controls))
        if self.states is not None:
            object.__setattr__(self, "states", _frozen(self.states))

    @property
    def dim(self) -> int:
        return int(self.phi.shape[0])

    def reward(self, w: ArrayLike) -> float:
        """Linear reward ``phi . w``."""
        return float(self.phi @ np.asarray(w, dtype=float))


@dataclass(frozen=True, eq=False)
class TrajectorySet:
    """N trajectories from one start state, stored column-wise for vectorised work.

    ``phi`` is (N, d); ``controls`` and ``states``, when given, have N as their
    first axis.  Indexing gives a :class:`Trajectory`; ``take`` gives a subset.
    """

    phi: NDArray[np.float64]
    state: Any = None
    controls: NDArray[np.float64] | None = None
    states: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        phi = _features(self.phi, "TrajectorySet.phi", 2)
        if phi.shape[0] < 1:
            raise ShapeError(f"a TrajectorySet needs at least one trajectory, got {phi.shape=}")
        object.__setattr__(self, "phi", _frozen(phi))
        for attr in ("controls", "states"):
            value = getattr(self, attr)
            if value is not None:
                value = _frozen(value)
                if value.shape[0] != phi.shape[0]:
                    raise ShapeError(f"{attr} has {value.shape[0]} rows but phi has {phi.shape[0]}")
                object.__setattr__(self, attr, value)

    def __len__(self) -> int:
        return int(self.phi.shape[0])

    @property
    def nbytes(self) -> int:
        """Bytes held by its arrays (features, controls, state paths): what a cache of sets weighs."""
        return sum(a.nbytes for a in (self.phi, self.controls, self.states) if isinstance(a, np.ndarray))

    @property
    def dim(self) -> int:
        return int(self.phi.shape[1])

    def __getitem__(self, i: int) -> Trajectory:
        i = int(i)
        return Trajectory(
            phi=self.phi[i],
            state=self.state,
            controls=None if self.controls is None else self.controls[i],
            states=None if self.states is None else self.states[i],
        )

    def take(self, indices: Any) -> TrajectorySet:
        idx = np.asarray(indices, dtype=int).reshape(-1)
        return TrajectorySet(
            phi=self.phi[idx],
            state=self.state,
            controls=None if self.controls is None else self.controls[idx],
            states=None if self.states is None else self.states[idx],
        )

    @classmethod
    def from_trajectories(cls, trajectories: list[Trajectory], state: Any = None) -> TrajectorySet:
        if not trajectories:
            raise ShapeError("from_trajectories needs at least one trajectory")
        has_controls = all(t.controls is not None for t in trajectories)
        has_states = all(t.states is not None for t in trajectories)
        return cls(
            phi=np.stack([t.phi for t in trajectories]),
            state=trajectories[0].state if state is None else state,
            controls=np.stack([t.controls for t in trajectories if t.controls is not None]) if has_controls else None,
            states=np.stack([t.states for t in trajectories if t.states is not None]) if has_states else None,
        )


@dataclass(frozen=True, eq=False)
class Query:
    """A question put to the teacher.

    ``kind`` is the interaction type (an :class:`~inquire_opt.core.interactions.InteractionType`
    instance; ``interaction`` is its name); ``trajectories`` are the candidates
    shown (the whole sample set T for a demonstration, the pair for a
    preference, the one trajectory for a correction or binary query);
    ``samples`` is the sample set T the query was selected from.  Build queries
    with ``kind.make_query(index, samples)``, which checks their shape.
    """

    kind: Any
    state: Any
    trajectories: TrajectorySet
    samples: TrajectorySet | None = None
    index: Any = None

    def __post_init__(self) -> None:
        if not all(hasattr(self.kind, a) for a in ("name", "implication", "validate_query")):
            raise ConfigurationError(
                f"a Query's kind must be an interaction type (e.g. get_interaction('preference')), got {self.kind!r}; "
                "build queries with InteractionType.make_query"
            )
        if not isinstance(self.trajectories, TrajectorySet):
            raise ConfigurationError(f"a Query shows a TrajectorySet, got {type(self.trajectories).__name__}")
        if self.samples is not None and not isinstance(self.samples, TrajectorySet):
            raise ConfigurationError(f"a Query's samples must be a TrajectorySet, got {type(self.samples).__name__}")
        _check_index(self.index)
        self.kind.validate_query(self)

    @property
    def interaction(self) -> str:
        """The interaction type's name."""
        name: str = self.kind.name
        return name


class Skip:
    """The answer of a teacher who declines a question (:data:`SKIP`, the only instance):
    the query and its cost are recorded, and the learner's belief does not change."""

    _instance: Skip | None = None

    def __new__(cls) -> Skip:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "SKIP"

    def __reduce__(self) -> tuple[type[Skip], tuple[()]]:
        return (Skip, ())


#: a declined question (see :class:`Skip`)
SKIP = Skip()

#: a demonstration's or correction's trajectory, a chosen index, a binary answer, a ranking's order
Answer = Trajectory | int | bool | tuple[int, ...]


@dataclass(frozen=True, eq=False)
class Feedback:
    """The teacher's answer to a query, and what it implies for learning (Table 1).

    ``answer`` is a :class:`Trajectory` for a demonstration or correction, the
    index (0 or 1) of the chosen trajectory for a preference, and a bool for
    binary feedback.  ``contrast`` is the freshly sampled set T that binary
    feedback is judged against.  ``c_plus`` (k+, d) and ``c_minus`` (k-, d) are
    the accepted and rejected feature sets that enter the likelihood (Eq. 11);
    ``log_weights`` is None or the log-weights of their rows (the type's
    ``log_weights``, e.g. binary feedback's mean over T).
    """

    query: Query
    answer: Answer
    contrast: TrajectorySet | None = None
    c_plus: NDArray[np.float64] = field(init=False, repr=False)
    c_minus: NDArray[np.float64] = field(init=False, repr=False)
    log_weights: tuple[NDArray[np.float64], NDArray[np.float64]] | None = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        if not isinstance(self.query, Query):
            raise ConfigurationError(f"Feedback answers a Query, got {type(self.query).__name__}")
        try:
            c_plus, c_minus = self.query.kind.implication(self)
        except InquireError:
            raise
        except (IndexError, KeyError, TypeError, ValueError) as exc:  # an answer of the wrong kind
            hint = (
                " (an answer that picks a trajectory is an integer index)"
                if isinstance(self.answer, (float, np.floating))
                else ""
            )
            raise ConfigurationError(
                f"{self.query.interaction} feedback cannot take the answer {self.answer!r:.60} "
                f"({type(self.answer).__name__}){hint}: {type(exc).__name__}: {exc}"
            ) from exc
        c_plus = as_features(c_plus, name="c_plus")
        c_minus = as_features(c_minus, name="c_minus")
        if c_plus.shape[0] < 1 or c_minus.shape[0] < 1:
            raise ShapeError(f"feedback needs non-empty c+ and c-, got {c_plus.shape=} {c_minus.shape=}")
        if c_plus.shape[1] != c_minus.shape[1]:
            raise ShapeError(f"c+ and c- disagree in feature dimension: {c_plus.shape=} {c_minus.shape=}")
        object.__setattr__(self, "c_plus", _frozen(c_plus))
        object.__setattr__(self, "c_minus", _frozen(c_minus))
        weights = getattr(self.query.kind, "log_weights", lambda _: None)(self)
        if weights is not None:
            plus_w, minus_w = (np.asarray(x, dtype=float) for x in weights)
            if plus_w.shape != (len(c_plus),) or minus_w.shape != (len(c_minus),):
                raise ShapeError(
                    f"log-weights {plus_w.shape}/{minus_w.shape} do not match c+ {c_plus.shape} and c- {c_minus.shape}"
                )
            if not (np.all(np.isfinite(plus_w)) and np.all(np.isfinite(minus_w))):
                raise ConfigurationError("feedback log-weights must be finite")
            object.__setattr__(self, "log_weights", (_frozen(plus_w), _frozen(minus_w)))

    @property
    def interaction(self) -> str:
        return self.query.interaction


@dataclass(frozen=True, eq=False)
class Belief:
    """The learner's belief: ``omega`` (M, d) unit samples of the weight distribution
    and ``w_hat`` (d,), the point estimate reported after each query."""

    omega: NDArray[np.float64]
    w_hat: NDArray[np.float64]
    info: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        omega = _features(self.omega, "Belief.omega", 2)
        w_hat = _features(self.w_hat, "Belief.w_hat", 1)
        if omega.shape[0] < 1:
            raise ShapeError(f"a belief needs M >= 1 samples, got {omega.shape=}")
        if omega.shape[1] != w_hat.shape[0]:
            raise ShapeError(f"omega and w_hat disagree in dimension: {omega.shape=} {w_hat.shape=}")
        object.__setattr__(self, "omega", _frozen(unit_rows(omega)))
        object.__setattr__(self, "w_hat", _frozen(unit_rows(w_hat[None])[0]))

    @property
    def dim(self) -> int:
        return int(self.w_hat.shape[0])

    @property
    def size(self) -> int:
        return int(self.omega.shape[0])

    @property
    def mean(self) -> NDArray[np.float64]:
        """The normalised mean of the samples, mean(Omega): the estimate the paper's
        Algorithms 1 and 3 report (``w_hat`` is the converged maximum-likelihood fit).
        A mean of zero length (samples that cancel) falls back to ``w_hat``."""
        m = self.omega.mean(axis=0)
        norm = float(np.linalg.norm(m))
        return m / norm if norm > 1e-12 else self.w_hat

    @property
    def spread(self) -> float:
        """Mean distance of the samples to their mean: how far the belief is from collapsed."""
        return float(np.mean(np.linalg.norm(self.omega - self.omega.mean(axis=0), axis=1)))

    @classmethod
    def uniform(cls, dim: int, size: int, rng: np.random.Generator) -> Belief:
        """M samples uniform on the unit sphere; ``w_hat`` their normalised mean."""
        if size < 1:
            raise ConfigurationError(f"the number of weight samples M must be >= 1, got {size}")
        omega = unit_rows(rng.standard_normal((size, dim)))
        mean = omega.mean(axis=0)
        w_hat = mean if np.linalg.norm(mean) > 1e-12 else omega[0]
        return cls(omega=omega, w_hat=w_hat)
