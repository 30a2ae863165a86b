"""Deprecated import path of the weight-solver interface, now
:mod:`inquire_opt.learning.weight_solvers` (``WeightSolver``, ``SolverResult``,
``SolverStatus``, ``SOLVERS``, ``check_result``, ...).  Every name still works from here for
one release, with a ``DeprecationWarning``; the implementations are in the top-level
``solvers`` package."""

from __future__ import annotations

import warnings
from typing import Any

from inquire_opt.learning import weight_solvers as _new

__all__: list[str] = []  # nothing is exported from the old path: its names warn when asked for


def __getattr__(name: str) -> Any:
    """``name`` from :mod:`inquire_opt.learning.weight_solvers`, with a ``DeprecationWarning``."""
    if name.startswith("__"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_new, name)  # an unknown name: AttributeError, as from any module
    warnings.warn(
        f"inquire_opt.learning.solvers is deprecated and will be removed in the next release; "
        f"import {name} from inquire_opt.learning.weight_solvers",
        DeprecationWarning,
        stacklevel=2,
    )
    return value
