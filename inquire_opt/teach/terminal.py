"""A teacher at the terminal, for preference and binary queries (``inquire-opt teach --terminal``).

Each trajectory is described in words (:meth:`View.describe`: the linear system's final
distance to the goal and effort, the lander's outcome, the topping's position and gap);
the person types ``1``/``2`` or ``y``/``n``.  The learning run is ``run_unit`` itself, so
the run folder holds the same records as ``inquire-opt run``.
"""

from __future__ import annotations

import sys
from typing import IO

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.teacher import Teacher
from inquire_opt.core.types import Query
from inquire_opt.errors import ConfigurationError

__all__ = ["TerminalTeacher", "TERMINAL_INTERACTIONS"]

TERMINAL_INTERACTIONS = ("preference", "binary")


class TerminalTeacher(Teacher):
    """Asks the person at ``stdin``/``stdout``; end of input stops the run (KeyboardInterrupt)."""

    name = "terminal"

    def __init__(self, domain: Domain, w_star=None, *, stdin: IO | None = None, stdout: IO | None = None,
                 total: int | None = None) -> None:
        super().__init__(domain, None)
        from inquire_opt.teach.views import make_view

        self.view = make_view(domain)
        self.stdin, self.stdout, self.total, self.asked = stdin or sys.stdin, stdout or sys.stdout, total, 0

    def can_answer(self, interaction: str) -> bool:
        return interaction in TERMINAL_INTERACTIONS

    def _read(self, prompt: str, allowed: dict):
        while True:
            self.stdout.write(prompt)
            self.stdout.flush()
            line = self.stdin.readline()
            if not line:
                raise KeyboardInterrupt("end of input")
            value = allowed.get(line.strip().lower())
            if value is not None:
                return value
            self.stdout.write(f"  please type one of {', '.join(sorted(allowed))}\n")

    def answer(self, query: Query, rng: np.random.Generator):
        self.asked += 1
        of = f" of {self.total}" if self.total else ""
        self.stdout.write(f"\nquery {self.asked}{of} ({query.interaction})\n")
        shown = query.trajectories
        if query.interaction == "preference":
            for i in range(2):
                self.stdout.write(f"  {i + 1}: {self.view.describe(shown[i])}\n")
            return self._read("which is better? [1/2] ", {"1": 0, "2": 1})
        if query.interaction == "binary":
            self.stdout.write(f"  {self.view.describe(shown[0])}\n")
            return self._read("is this good? [y/n] ", {"y": True, "yes": True, "n": False, "no": False})
        raise ConfigurationError(f"the terminal teacher cannot answer {query.interaction} queries")
