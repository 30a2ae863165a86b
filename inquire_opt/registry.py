"""Name -> plugin registries, with lazy ``"module:attr"`` entries and plugins from anywhere.

A registry maps a public name (``"preference"``, ``"parameter-estimation"``,
``"gradient-ascent"``) to an object or to a string ``"package.module:Attr"``
that is imported only when the name is first looked up.  This keeps heavy
optional dependencies (CasADi, Box2D, cvxpy) out of ``import inquire_opt`` and
lets the core name ``inquire_opt.domains`` and ``inquire_opt.solvers`` without
importing them.

A plugin can live anywhere; there are three ways to reach it:

- **a reference**: every lookup also accepts ``"package.module:Name"``
  itself (``make_domain("mylab.toy:ToyDomain")``), in Python, in configuration
  files and on the command line; the reference is a string, so it travels
  with a configuration to worker processes, which import the same module;
- **registration**: ``DOMAINS.register("toy", Toy)`` in the user's code.  Names
  registered at run time (not by inquire-opt itself) are listed by
  :func:`plugin_snapshot`, which a campaign ships to its workers
  (:func:`install_plugins`), so a parallel campaign sees what the caller
  registered;
- **entry points** of installed packages: a registry with an entry-point
  ``group`` (``inquire_opt.domains``, ``inquire_opt.interactions``, ...) finds
  ``name = "package.module:Attr"`` entries of that group the first time an
  unknown name is asked for.

An unknown name raises :class:`UnknownNameError` listing the closest known names.
"""

from __future__ import annotations

import difflib
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Iterator
from importlib import metadata
from pathlib import Path
from typing import Any, Generic, TypeGuard, TypeVar

from inquire_opt.errors import ConfigurationError, UnknownNameError

__all__ = [
    "Registry",
    "load_entry_point",
    "is_reference",
    "plugin_snapshot",
    "install_plugins",
    "import_plugins",
    "import_module_checked",
    "working_directory_plugins",
    "added_plugin_paths",
    "seal_builtins",
    "subclass_of",
    "instance_of",
]

T = TypeVar("T")

#: every registry, by kind, so a snapshot of runtime registrations can cover them all
_REGISTRIES: dict[str, Registry] = {}


def is_reference(name: object) -> TypeGuard[str]:
    """Whether ``name`` is a ``"package.module:Attr"`` reference rather than a registered name."""
    if not isinstance(name, str):
        return False
    module, sep, attr = name.partition(":")
    return bool(sep and module and attr) and all(p.isidentifier() for p in module.split(".") + attr.split("."))


def load_entry_point(spec: str) -> Any:
    """Import ``"package.module:attr"`` (``attr`` may be dotted) and return the attribute."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"entry point must look like 'module:attr', got {spec!r}")
    obj: Any = import_module_checked(module_name, f"{module_name!r} for {spec!r}")
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ConfigurationError(f"module {module_name!r} has no attribute {attr!r} (reference {spec!r})") from None
    return obj


def import_plugins(modules) -> None:
    """Import each named module (whose import registers its plugins)."""
    for module in modules:
        import_module_checked(module, f"plugin module {module!r}")


def working_directory_plugins(modules, directory: str | os.PathLike | None = None) -> str | None:
    """Make the plugin modules named on the command line (``--plugin mylab``) importable from
    ``directory`` (the working directory), as ``python -m`` would: when one of them is not found
    on ``sys.path`` but its top-level module (``mylab.py``) or package (``mylab/``) is in the
    folder, the folder is appended to ``sys.path`` (after everything installed, so it shadows
    nothing) and returned; otherwise nothing changes and ``None`` is returned.

    Only the modules the user names are looked for: a results folder's configuration never
    reaches this function, so what it names is still imported only as
    :mod:`inquire_opt.running.integrity` allows.  Worker processes started by ``loky`` inherit
    ``sys.path``; the Ray backend passes the folder on in ``PYTHONPATH``
    (:func:`added_plugin_paths`)."""
    folder = Path(os.getcwd() if directory is None else directory).resolve()
    for module in modules:
        top = module.partition(":")[0].split(".")[0] if isinstance(module, str) else ""
        if not top.isidentifier() or importlib.util.find_spec(top) is not None:
            continue
        if (folder / f"{top}.py").is_file() or (folder / top).is_dir():
            if str(folder) not in sys.path:
                sys.path.append(str(folder))
                importlib.invalidate_caches()
            _ADDED_PATHS.append(str(folder))
            return str(folder)
    return None


#: folders :func:`working_directory_plugins` added to ``sys.path`` in this process
_ADDED_PATHS: list[str] = []


def added_plugin_paths() -> tuple[str, ...]:
    """The folders :func:`working_directory_plugins` made importable in this process (for
    worker processes that do not inherit ``sys.path``)."""
    return tuple(dict.fromkeys(_ADDED_PATHS))


def import_module_checked(module: str, label: str) -> Any:
    """``importlib.import_module(module)``, with every way a plugin module can fail on import (not
    found, a syntax error, an exception, ``sys.exit``) as one :class:`ConfigurationError` line that
    names it (``label``: "plugin module 'x'") and what went wrong; an interrupt stays an interrupt."""
    if not isinstance(module, str) or not module:
        raise ConfigurationError(f"a plugin module is named by a non-empty string, got {module!r}")
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise ConfigurationError(
            f"cannot import {label}: {exc}; is the plugin's package installed or on PYTHONPATH?"
        ) from None
    except SyntaxError as exc:
        where = f"{exc.filename}, line {exc.lineno}" if exc.filename else "its source"
        raise ConfigurationError(f"cannot import {label}: a syntax error at {where}: {exc.msg}") from None
    except SystemExit as exc:
        raise ConfigurationError(f"cannot import {label}: importing it called sys.exit({exc.code!r})") from None
    except ConfigurationError:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever the module raised while it was imported
        raise ConfigurationError(f"cannot import {label}: importing it raised {type(exc).__name__}: {exc}") from exc


class Registry(Generic[T]):
    """A mapping from names to plugins, resolved lazily.

    ``coerce(obj, reference)`` turns what a reference or entry point names into
    what the registry holds (for example a class into an instance) and may
    raise :class:`ConfigurationError`; ``group`` is the entry-point group
    searched for unknown names.

    >>> r = Registry("widget")
    >>> r.register("round", "math:pi")
    >>> r.get("round")
    3.141592653589793
    >>> r.get("math:tau")
    6.283185307179586
    """

    def __init__(self, kind: str, *, group: str | None = None, coerce: Callable[[Any, str], Any] | None = None) -> None:
        self.kind = kind
        self.group = group
        self._coerce = coerce
        self._entries: dict[str, Any] = {}
        self._builtin: set[str] = set()
        self._scanned_entry_points = False
        _REGISTRIES.setdefault(kind, self)

    def register(self, name: str, entry: Any, *, replace: bool = False, builtin: bool = False) -> None:
        """Register ``entry`` (an object or a ``"module:attr"`` string) under ``name``.
        ``builtin`` marks inquire-opt's own plugins (they are not shipped to workers)."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name must be a non-empty string, got {name!r}")
        if name in self._entries and not replace:
            raise ValueError(f"{self.kind} {name!r} is already registered; pass replace=True to override")
        self._entries[name] = entry
        if builtin:
            self._builtin.add(name)
        else:
            self._builtin.discard(name)

    def unregister(self, name: str) -> None:
        """Remove ``name`` (a plugin's tests use it to clean up)."""
        self._entries.pop(name, None)
        self._builtin.discard(name)

    def get(self, name: str) -> T:
        """The plugin registered as ``name`` (importing it on first use), or the object a
        ``"module:attr"`` reference names, or an installed entry point of the group."""
        if isinstance(name, str) and name not in self._entries:
            if is_reference(name):
                self._entries[name] = self._adopt(load_entry_point(name), name)
            elif self.group is not None:
                self._load_entry_points()
        if not isinstance(name, str) or name not in self._entries:
            raise UnknownNameError(self.unknown_message(name))
        entry = self._entries[name]
        if isinstance(entry, str):
            entry = self._adopt(load_entry_point(entry), entry)
            self._entries[name] = entry
        return entry

    def _adopt(self, obj: Any, reference: str) -> Any:
        return self._coerce(obj, reference) if self._coerce is not None else obj

    def _load_entry_points(self) -> None:
        if self._scanned_entry_points or self.group is None:  # a registry without a group has no entry points
            return
        self._scanned_entry_points = True
        for ep in metadata.entry_points(group=self.group):
            self._entries.setdefault(ep.name, ep.value)

    def unknown_message(self, name: object) -> str:
        known = sorted(self._entries)
        close = difflib.get_close_matches(str(name), known, n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        return (
            f"unknown {self.kind} {name!r}.{hint} Known: {', '.join(known)}"
            " (or give a plugin as 'package.module:Name')."
        )

    def names(self) -> list[str]:
        """Registered names, references resolved so far excluded."""
        return [n for n in self._entries if not is_reference(n)]

    def runtime_entries(self) -> dict[str, Any]:
        """Entries registered at run time (not inquire-opt's own, not references)."""
        return {n: e for n, e in self._entries.items() if n not in self._builtin and not is_reference(n)}

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())


def plugin_snapshot() -> tuple[tuple[str, str, Any], ...]:
    """Every runtime registration, as ``(registry kind, name, entry)`` triples in
    registration order: what a worker process needs to see the caller's plugins."""
    return tuple(
        (kind, name, entry) for kind, reg in _REGISTRIES.items() for name, entry in reg.runtime_entries().items()
    )


def install_plugins(snapshot) -> None:
    """Register a :func:`plugin_snapshot` in this process (a worker)."""
    for kind, name, entry in snapshot:
        registry = _REGISTRIES.get(kind)
        if registry is None:
            raise ConfigurationError(f"no {kind!r} registry in this process to install plugin {name!r} into")
        if registry._entries.get(name) is not entry:
            registry.register(name, entry, replace=True)


def seal_builtins() -> None:
    """Mark every entry registered so far as inquire-opt's own (called once, at the end of
    ``import inquire_opt``, after every built-in plugin has registered itself)."""
    for registry in _REGISTRIES.values():
        registry._builtin.update(n for n in registry._entries if not is_reference(n))


def subclass_of(base: type) -> Callable[[Any, str], Any]:
    """A ``coerce`` for registries of classes: a reference must name a subclass of ``base``."""

    def check(obj: Any, reference: str) -> Any:
        if not (isinstance(obj, type) and issubclass(obj, base)):
            raise ConfigurationError(f"{reference!r} names {obj!r}, which is not a {base.__name__} subclass")
        return obj

    return check


def instance_of(base: type) -> Callable[[Any, str], Any]:
    """A ``coerce`` for registries of instances: a class is instantiated without arguments."""

    def check(obj: Any, reference: str) -> Any:
        if isinstance(obj, type) and issubclass(obj, base):
            obj = obj()
        if not isinstance(obj, base):
            raise ConfigurationError(f"{reference!r} names {obj!r}, which is not a {base.__name__} (class or instance)")
        return obj

    return check
