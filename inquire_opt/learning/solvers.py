"""Deprecated import path of the weight-solver interface, now
:mod:`inquire_opt.learning.weight_solvers` (``WeightSolver``, ``SolverResult``,
``SolverStatus``, ``SOLVERS``, ``check_result``, ...).  Every name still works from here for
one release, with a ``DeprecationWarning``; the implementations are in the top-level
``solvers`` package."""

from __future__ import annotations

from inquire_opt._deprecated import renamed_module
from inquire_opt.learning import weight_solvers as _new

__all__: list[str] = []  # nothing is exported from the old path: its names warn when asked for
__getattr__ = renamed_module(
    __name__,
    _new,
    "inquire_opt.learning.solvers is deprecated and will be removed in the next release; "
    "import {name} from inquire_opt.learning.weight_solvers",
)
