"""Deprecated: renamed :mod:`inquire_opt.running.robustness_campaigns` (the robustness study's
campaigns, one per teacher noise level, and their run).

Every name imported from here is that module's own object, with a :class:`DeprecationWarning`
that names the new path.  The alias is kept for one release, then removed.
"""

from __future__ import annotations

from inquire_opt._deprecated import renamed_module
from inquire_opt.running import robustness_campaigns as _renamed

__all__ = list(_renamed.__all__)
__getattr__ = renamed_module(__name__, _renamed)
