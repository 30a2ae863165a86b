"""The teacher interface: whoever answers the learner's queries.

A teacher is built for one task (a domain and, for a simulated teacher, the
ground truth ``w*``) and has one job, :meth:`Teacher.answer`: the answer to a
query, in the form the query's interaction type expects (a :class:`Trajectory`
for a demonstration or correction, the index of the chosen trajectory for a
preference, a bool for binary feedback).  The oracle of Appendix B.2 is one
implementation (:mod:`inquire_opt.teachers.oracle`); noisy simulated teachers
and a person are others.  Teachers are found by name through :data:`TEACHERS`
or by a ``"package.module:Class"`` reference, and built by :func:`make_teacher`
as ``cls(domain, w_star, **options)``.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections import Counter
from typing import Any, ClassVar

import numpy as np

from inquire_opt._validate import parse_options
from inquire_opt.core.domain import Domain
from inquire_opt.core.options import check_options, options_schema
from inquire_opt.core.types import Query
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import Registry, subclass_of

__all__ = ["Teacher", "TEACHERS", "make_teacher", "split_teacher"]


class Teacher(ABC):
    """Answers queries.  ``stats`` counts what the teacher wants recorded per learning
    run (answers per type, fallbacks); numeric entries go to the run's unit record."""

    name: ClassVar[str] = "teacher"

    def __init__(self, domain: Domain, w_star: np.ndarray | None = None) -> None:
        self.domain = domain
        self.w_star = None if w_star is None else domain.check_weights(w_star)
        self.stats: Counter[str] = Counter()

    @abstractmethod
    def answer(self, query: Query, rng: np.random.Generator) -> Any:
        """The answer to ``query``; every random draw comes from ``rng``."""

    def can_answer(self, interaction: str) -> bool:
        """Whether this teacher answers queries of the named interaction type."""
        return True


TEACHERS: Registry[type[Teacher]] = Registry("teacher", group="inquire_opt.teachers", coerce=subclass_of(Teacher))
TEACHERS.register("oracle", "inquire_opt.teachers.oracle:OracleTeacher")
TEACHERS.register("noisy", "inquire_opt.teachers.noisy:NoisyTeacher")


def make_teacher(teacher: str | type, domain: Domain, w_star: np.ndarray | None, **options: Any) -> Teacher:
    """A teacher for ``domain`` and ``w_star`` from a registered name, a
    ``"module:Class"`` reference or a :class:`Teacher` subclass, with ``options``."""
    cls = TEACHERS.get(teacher) if isinstance(teacher, str) else teacher
    if not (isinstance(cls, type) and issubclass(cls, Teacher)):
        raise ConfigurationError(f"teacher {teacher!r} is not a Teacher subclass (got {cls!r})")
    check_options(f"teacher {getattr(cls, 'name', teacher)!r}", options_schema(cls, skip=("domain", "w_star")), options)
    try:
        inspect.signature(cls).bind(domain, w_star, **options)
    except TypeError as exc:
        raise ConfigurationError(f"teacher {cls.name!r}: bad options {sorted(options)}: {exc}") from None
    return cls(domain, w_star, **options)


def split_teacher(text: str) -> tuple[str, dict[str, Any]]:
    """``"noisy:beta=2,binary.epsilon=0.3"`` -> ``("noisy", {"beta": 2, "binary.epsilon": 0.3})``:
    a teacher name with inline options, read as ``--teacher-option`` reads them (each VALUE as
    JSON, else as text).  A ``"package.module:Class"`` reference (no ``=`` after the colon)
    is returned whole."""
    name, sep, rest = str(text).partition(":")
    if not sep or "=" not in rest:
        return str(text), {}
    pairs: list[str] = []
    for piece in rest.split(","):
        if "=" in piece or not pairs:
            pairs.append(piece.strip())
        else:  # a comma inside a JSON value
            pairs[-1] += "," + piece
    return name.strip(), parse_options(pairs, "teacher")
