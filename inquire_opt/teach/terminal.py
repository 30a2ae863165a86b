"""A teacher at the terminal, for any kind of question with a finite choice set
(``inquire-opt teach --terminal``).

Each shown trajectory is described in words (:meth:`View.describe`: the linear system's
final distance to the goal and effort, the lander's outcome, the topping's position and
gap), then the type's choices (:meth:`InteractionType.choice_labels`); the person types the
answer the type reads (:meth:`InteractionType.parse_text`: ``a``/``b`` for a comparison,
``y``/``n`` for a yes-or-no question, a number otherwise) or ``s`` to skip.  Types whose
answer is a trajectory (``answers_in_terminal`` false: demonstrations, corrections) need the
study app.  The learning run is ``run_unit`` itself, so the run folder holds the same records
as ``inquire-opt run``.
"""

from __future__ import annotations

import sys
from typing import IO

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.interactions import INTERACTIONS
from inquire_opt.core.teacher import Teacher
from inquire_opt.core.types import SKIP, Query
from inquire_opt.errors import ConfigurationError

__all__ = ["TerminalTeacher", "terminal_interactions"]


def terminal_interactions(names=None) -> tuple[str, ...]:
    """The interaction types (of ``names``, default every registered one) a person can answer
    in the terminal."""
    names = list(INTERACTIONS) if names is None else list(names)
    return tuple(n for n in names if INTERACTIONS.get(n).answers_in_terminal)


class TerminalTeacher(Teacher):
    """Asks the person at ``stdin``/``stdout``; end of input stops the run (KeyboardInterrupt)."""

    name = "terminal"

    def __init__(
        self,
        domain: Domain,
        w_star=None,
        *,
        stdin: IO | None = None,
        stdout: IO | None = None,
        total: int | None = None,
    ) -> None:
        super().__init__(domain, None)
        from inquire_opt.teach.views import make_view

        self.view = make_view(domain)
        self.stdin, self.stdout, self.total, self.asked = stdin or sys.stdin, stdout or sys.stdout, total, 0

    def can_answer(self, interaction: str) -> bool:
        return interaction in INTERACTIONS and INTERACTIONS.get(interaction).answers_in_terminal

    def answer(self, query: Query, rng: np.random.Generator):
        kind = query.kind
        if not kind.answers_in_terminal:
            raise ConfigurationError(
                f"the terminal teacher cannot answer {query.interaction} queries "
                "(their answer is a trajectory: use the study app)"
            )
        self.asked += 1
        of = f" of {self.total}" if self.total else ""
        self.stdout.write(f"\nquery {self.asked}{of} ({kind.label or kind.name})\n")
        if kind.prompt:
            self.stdout.write(f"{kind.prompt}\n")
        shown = query.trajectories
        for i in range(len(shown)):
            letter = f"{chr(65 + i)}: " if len(shown) > 1 else ""
            self.stdout.write(f"  {letter}{self.view.describe(shown[i])}\n")
        labels = kind.choice_labels(query)
        self.stdout.write(
            "  answers: " + "; ".join(f"{i + 1} = {label}" for i, label in enumerate(labels)) + "; s = skip\n"
        )
        while True:
            self.stdout.write("your answer: ")
            self.stdout.flush()
            line = self.stdin.readline()
            if not line:
                raise KeyboardInterrupt("end of input")
            if line.strip().lower() in ("s", "skip"):
                return SKIP
            try:
                return kind.parse_text(line, query)
            except ValueError as exc:
                self.stdout.write(f"  {exc} (or s to skip)\n")
