"""A person's answers: checked against the pending query, saved as JSON, turned into the
learner's form (the interface of :class:`~inquire_opt.core.teacher.Teacher`).

Saved forms (the request body without its ``"query"`` index) are the widgets' (see
:mod:`inquire_opt.teach.widgets`): ``{"choice": i}`` for a finite choice set,
``{"controls": ...}`` or ``{"alternative": i}`` for a trajectory the person made or picked,
``{"order": [...]}`` for a ranking, and ``{"skip": true}`` for a declined question, which
every type accepts.  The interaction type checks its own forms
(:meth:`InteractionType.parse_answer`).

Anything else is an :class:`AnswerError` with an HTTP status (4xx) and a message, and
changes nothing.
"""

from __future__ import annotations

import re
from typing import Any

from inquire_opt.core.types import SKIP, Query
from inquire_opt.errors import InquireError

__all__ = ["AnswerError", "parse_body", "learner_answer"]

_KEY = re.compile(r"^[a-z][a-z_]{0,23}$")


class AnswerError(InquireError):
    """A refused answer: ``status`` (HTTP 4xx) and a message for the person."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status, self.message = int(status), message


def _integer(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise AnswerError(422, f"{what} must be an integer, got {value!r:.40}")
    return value


def parse_body(body: Any) -> tuple[int, dict]:
    """(query index k, the saved form) of a request body, checked for shape only."""
    if not isinstance(body, dict):
        raise AnswerError(400, 'an answer is a JSON object such as {"query": 1, "choice": 0}')
    k = _integer(body.get("query"), '"query" (the number of the query answered)')
    keys = sorted(set(body) - {"query"})
    if len(keys) != 1 or not isinstance(keys[0], str) or not _KEY.match(keys[0]):
        raise AnswerError(
            422,
            'an answer has "query" and one answer field, such as "choice", "controls", '
            '"alternative", "order" or "skip"',
        )
    return k, {keys[0]: body[keys[0]]}


class _Person:
    """What a type's ``parse_answer`` may use: ``make(controls)`` builds a trajectory from the
    person's controls (the domain's view), ``alternatives()`` the offered alternatives."""

    def __init__(self, query: Query, view, alternatives) -> None:
        self._query, self._view, self._alternatives = query, view, alternatives

    def make(self, controls: Any):
        return self._view.make(self._query.state, controls)

    def alternatives(self):
        return self._alternatives() if callable(self._alternatives) else self._alternatives


def learner_answer(saved: dict, query: Query, view, alternatives=None) -> Any:
    """The learner's form of the saved answer ``saved`` to ``query`` (the type's own
    :meth:`~inquire_opt.core.interactions.InteractionType.parse_answer`), or
    :data:`~inquire_opt.core.types.SKIP` for ``{"skip": true}``."""
    if set(saved) == {"skip"}:
        if saved["skip"] is not True:
            raise AnswerError(422, 'a skip is {"skip": true}')
        return SKIP
    try:
        return query.kind.parse_answer(saved, query, _Person(query, view, alternatives))
    except AnswerError:
        raise
    except ValueError as exc:
        raise AnswerError(422, str(exc)) from None
