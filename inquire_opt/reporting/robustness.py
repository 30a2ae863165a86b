"""Deprecated: renamed :mod:`inquire_opt.reporting.robustness_report` (the robustness study's
tables and figures).

Every name imported from here is that module's own object, with a :class:`DeprecationWarning`
that names the new path.  The alias is kept for one release, then removed.
"""

from __future__ import annotations

from inquire_opt._deprecated import renamed_module
from inquire_opt.reporting import robustness_report as _renamed

__all__ = list(_renamed.__all__)
__getattr__ = renamed_module(__name__, _renamed)
