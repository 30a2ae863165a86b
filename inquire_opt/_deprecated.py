"""Old import paths kept for one release after a module is renamed.

:func:`renamed_module` makes the old module's ``__getattr__``: every name asked of the old
path is the new module's own object, handed out with a :class:`DeprecationWarning` that names
the new path and points at the importing line.  Importing the old module alone does not warn.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from types import ModuleType
from typing import Any

__all__ = ["renamed_module"]


def renamed_module(old: str, new: ModuleType, message: str | None = None) -> Callable[[str], Any]:
    """The ``__getattr__`` of the module ``old``, renamed ``new``.  ``message``: the warning's text,
    ``{name}`` standing for the name asked for (default: that ``old`` is renamed, import from the
    new path).  Dunder names are not forwarded (the import system asks for some); a name the new
    module lacks raises the new module's AttributeError."""
    text = (
        message or f"{old} is renamed {new.__name__}: import {{name}} from there (the old path is kept for one release)"
    )

    def __getattr__(name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        value = getattr(new, name)
        warnings.warn(text.format(name=name), DeprecationWarning, stacklevel=2)
        return value

    return __getattr__
