"""Deprecated: renamed :mod:`inquire_opt.reporting.robustness_report` (the robustness study's
tables and figures).

Every name imported from here is that module's own object, with a :class:`DeprecationWarning`
that names the new path.  The alias is kept for one release, then removed.
"""

from __future__ import annotations

import warnings
from typing import Any

from inquire_opt.reporting import robustness_report as _renamed

__all__ = list(_renamed.__all__)


def __getattr__(name: str) -> Any:
    value = getattr(_renamed, name)  # an unknown name: the AttributeError of the new module
    warnings.warn(
        f"inquire_opt.reporting.robustness is renamed inquire_opt.reporting.robustness_report: "
        f"import {name} from there (the old path is kept for one release)",
        DeprecationWarning,
        stacklevel=2,
    )
    return value
