"""A person's answers: checked against the pending query, saved as JSON, turned into the
learner's form (the interface of :class:`~inquire_opt.core.teacher.Teacher`).

Saved forms (the request body without its ``"query"`` index):

- preference ``{"choice": 0 | 1}`` (the index of the chosen trajectory of the pair);
- binary ``{"good": true | false}``;
- correction and demonstration ``{"controls": ...}`` (the domain's controls: S x m numbers in
  [-1, 1], or the pizza's [x, y] in cm) or ``{"alternative": i}`` (one of the offered
  alternatives, :meth:`View.alternatives`).

Anything else is an :class:`AnswerError` with an HTTP status (4xx) and a message, and
changes nothing.
"""

from __future__ import annotations

from typing import Any

from inquire_opt.core.types import Query
from inquire_opt.errors import InquireError

__all__ = ["AnswerError", "parse_body", "learner_answer"]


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
        raise AnswerError(400, "an answer is a JSON object such as {\"query\": 1, \"choice\": 0}")
    k = _integer(body.get("query"), "\"query\" (the number of the query answered)")
    keys = sorted(set(body) - {"query"})
    if len(keys) != 1 or keys[0] not in ("choice", "good", "controls", "alternative"):
        raise AnswerError(422, "an answer has \"query\" and one of \"choice\", \"good\", \"controls\", \"alternative\"")
    return k, {keys[0]: body[keys[0]]}


def learner_answer(saved: dict, query: Query, view, alternatives=None) -> Any:
    """The learner's form of the saved answer ``saved`` to ``query``: an index (preference),
    a bool (binary) or a :class:`Trajectory` (correction, demonstration)."""
    kind = query.interaction
    (key, value), = saved.items()
    if kind == "preference":
        if key != "choice":
            raise AnswerError(422, "a preference answer is {\"choice\": 0 or 1}")
        choice = _integer(value, "choice")
        if choice not in (0, 1):
            raise AnswerError(422, f"choice {choice} does not exist: pick 0 (left) or 1 (right)")
        return choice
    if kind == "binary":
        if key != "good" or not isinstance(value, bool):
            raise AnswerError(422, "a binary answer is {\"good\": true or false}")
        return value
    if kind in ("correction", "demonstration"):
        if key == "controls":
            return view.make(query.state, value)
        if key == "alternative":
            i = _integer(value, "alternative")
            alts = alternatives() if callable(alternatives) else alternatives
            if alts is None or not 0 <= i < len(alts):
                raise AnswerError(422, f"alternative {i} does not exist")
            return alts[i]
        raise AnswerError(422, f"a {kind} answer is {{\"controls\": ...}} or {{\"alternative\": i}}")
    if key == "choice":  # a plugin type that picks one of the shown trajectories
        choice = _integer(value, "choice")
        if not 0 <= choice < len(query.trajectories):
            raise AnswerError(422, f"choice {choice} does not exist (0 .. {len(query.trajectories) - 1})")
        return choice
    raise AnswerError(422, f"this app cannot take answers to {kind} queries")
