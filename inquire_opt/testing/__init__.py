"""Public contract checkers for plugins, in the spirit of gymnasium's ``check_env``.

A researcher who writes a domain, an interaction type, a weight solver, a belief
sampler or a teacher runs the matching checker in their own CI::

    from inquire_opt.testing import check_domain
    report = check_domain(MyDomain(), n=8)      # raises ContractError on a broken rule
    print(report)                               # the rules that were checked

Every checker raises :class:`ContractError` (an :class:`~inquire_opt.errors.InquireError`
and an :class:`AssertionError`, so pytest shows it as a failed assertion) whose
message names the checker, the plugin and the broken rule, and returns a
:class:`CheckReport` listing the rules checked (and those skipped, with why)
when everything passes.

The module also ships the slow reference for the gains: :func:`enumerated_gain`
(Eq. 9 by plain loops over dense probabilities) and :func:`paper_gain` (Eq. 2 from
the paper's response model of each built-in type, Eq. 3-8, in linear space).
"""

from inquire_opt.testing._base import CheckReport, ContractError
from inquire_opt.testing.belief import check_belief
from inquire_opt.testing.domain import check_domain
from inquire_opt.testing.enumeration import (
    boltzmann,
    enumerated_gain,
    paper_choice_probabilities,
    paper_gain,
    paper_queries,
)
from inquire_opt.testing.interaction import check_interaction
from inquire_opt.testing.solver import check_solver
from inquire_opt.testing.teacher import check_teacher

__all__ = [
    "ContractError",
    "CheckReport",
    "check_domain",
    "check_interaction",
    "check_solver",
    "check_belief",
    "check_teacher",
    "enumerated_gain",
    "paper_gain",
    "paper_choice_probabilities",
    "paper_queries",
    "boltzmann",
]
