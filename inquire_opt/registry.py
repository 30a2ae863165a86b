"""Name -> plugin registries with lazy ``"module:attr"`` entry points.

A registry maps a public name (``"preference"``, ``"parameter-estimation"``,
``"gradient-ascent"``) to either an object or a string ``"package.module:Attr"``
that is imported only when the name is first looked up.  This keeps heavy
optional dependencies (CasADi, Box2D, cvxpy) out of ``import inquire_opt`` and
lets ``inquire_opt`` refer to ``domains`` and ``solvers`` without importing them
at module level.  An unknown name raises :class:`UnknownNameError` listing the
closest known names.
"""

from __future__ import annotations

import difflib
import importlib
from typing import Any, Generic, Iterator, TypeVar

from inquire_opt.errors import UnknownNameError

__all__ = ["Registry", "load_entry_point"]

T = TypeVar("T")


def load_entry_point(spec: str) -> Any:
    """Import ``"package.module:attr"`` and return the attribute."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"entry point must look like 'module:attr', got {spec!r}")
    module = importlib.import_module(module_name)
    try:
        return getattr(module, attr)
    except AttributeError as exc:
        raise ImportError(f"module {module_name!r} has no attribute {attr!r} (entry point {spec!r})") from exc


class Registry(Generic[T]):
    """A mapping from names to plugins, resolved lazily.

    >>> r = Registry("widget")
    >>> r.register("round", "math:pi")
    >>> r.get("round")
    3.141592653589793
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Any] = {}

    def register(self, name: str, entry: Any, *, replace: bool = False) -> None:
        """Register ``entry`` (an object or a ``"module:attr"`` string) under ``name``."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name must be a non-empty string, got {name!r}")
        if name in self._entries and not replace:
            raise ValueError(f"{self.kind} {name!r} is already registered; pass replace=True to override")
        self._entries[name] = entry

    def get(self, name: str) -> T:
        """Return the plugin registered as ``name``, importing it on first use."""
        if name not in self._entries:
            raise UnknownNameError(self.unknown_message(name))
        entry = self._entries[name]
        if isinstance(entry, str):
            entry = load_entry_point(entry)
            self._entries[name] = entry
        return entry

    def unknown_message(self, name: object) -> str:
        known = sorted(self._entries)
        close = difflib.get_close_matches(str(name), known, n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        return f"unknown {self.kind} {name!r}.{hint} Known: {', '.join(known)}."

    def names(self) -> list[str]:
        return list(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._entries))

    def __len__(self) -> int:
        return len(self._entries)
