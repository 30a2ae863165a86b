"""One option-schema layer for every plugin: what options a domain, a teacher, a weight solver
or a belief sampler takes (name, kind, range), declared or derived, and the check of given
options against it.

A plugin's schema is derived from its constructor's signature (:func:`options_schema`: the
keyword parameters, their annotations or defaults) or from its ``options`` defaults
(:func:`defaults_schema`, solvers and belief samplers), with the ranges it declares in a
class attribute ``option_ranges`` (name -> ``(low, high)``, None for an open end, or a tuple
of choices).  :func:`check_options` refuses, before any work starts, options that are not a
mapping, unknown keys (listing the known ones), values of the wrong kind and sizes out of
range, each as one :class:`~inquire_opt.errors.ConfigurationError` line.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from inquire_opt._validate import check_option_names
from inquire_opt.errors import ConfigurationError

__all__ = ["Option", "KINDS", "options_schema", "defaults_schema", "check_options", "check_plugin_options"]
#: kinds of option value: what each accepts
KINDS = {
    "int": "an integer",
    "number": "a number",
    "bool": "true or false",
    "text": "a string",
    "mapping": "a JSON object (mapping)",
    "sequence": "a list",
    "any": "any value",
}


@dataclass(frozen=True)
class Option:
    """One option of a plugin: ``name``, ``kind`` (a key of :data:`KINDS`), whether None is
    accepted, the closed range ``[low, high]`` of a number (None: unbounded) and ``choices``."""

    name: str
    kind: str = "any"
    optional: bool = False
    low: float | None = None
    high: float | None = None
    choices: tuple[Any, ...] | None = None

    def describe(self) -> str:
        text = (
            "a finite number"
            if self.kind == "number" and math.inf not in (self.high, -(self.low or 0.0))
            else KINDS[self.kind]
        ) + (" or null" if self.optional else "")
        if self.low is not None or self.high is not None:
            text += f" in [{'-inf' if self.low is None else f'{self.low:g}'}, {'inf' if self.high is None else f'{self.high:g}'}]"
        if self.choices:
            text += f" (one of {', '.join(map(str, self.choices))})"
        return text

    def check(self, owner: str, value: Any) -> None:
        """A :class:`ConfigurationError` unless ``value`` fits this option."""
        if value is None and self.optional:
            return
        checks: dict[str, Callable[[Any], bool]] = {
            "int": lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)),
            "number": lambda v: (
                isinstance(v, (int, float, np.integer, np.floating))
                and not isinstance(v, (bool, np.bool_))
                and not math.isnan(v)
            ),
            "bool": lambda v: isinstance(v, (bool, np.bool_)),
            "text": lambda v: isinstance(v, str),
            "mapping": lambda v: isinstance(v, Mapping),
            "sequence": lambda v: isinstance(v, (list, tuple)),
            "any": lambda v: True,
        }
        ok = checks[self.kind](value)
        if ok and self.kind == "number" and not math.isfinite(value):
            ok = math.inf in (self.high, -(self.low or 0.0))  # infinity only where the range names it
        if ok and self.kind in ("int", "number"):
            ok = (self.low is None or value >= self.low) and (self.high is None or value <= self.high)
        if ok and self.choices is not None:
            ok = value in self.choices
        if not ok:
            raise ConfigurationError(f"{owner} option {self.name} must be {self.describe()}, got {value!r:.80}")


_ANNOTATION_KINDS = (
    ("bool", "bool"),
    ("int", "int"),
    ("float", "number"),
    ("str", "text"),
    ("Mapping", "mapping"),
    ("dict", "mapping"),
    ("Sequence", "sequence"),
    ("tuple", "sequence"),
    ("list", "sequence"),
)


def _kind_of(annotation: Any, default: Any) -> tuple[str, bool]:
    """(kind, None accepted) from a parameter's annotation (a string under postponed evaluation,
    or a type) or, without one, from its default."""
    if annotation is inspect.Parameter.empty or annotation is Any:
        if default is inspect.Parameter.empty or default is None:
            return "any", True
        for kind, types in (
            ("bool", bool),
            ("int", int),
            ("number", float),
            ("text", str),
            ("mapping", dict),
            ("sequence", (list, tuple)),
        ):
            if isinstance(default, types):
                return kind, False
        return "any", True
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    parts = [p.strip() for p in text.split("|")]
    optional = "None" in parts or default is None
    kinds = set()
    for part in (p for p in parts if p != "None"):
        head = part.split("[")[0].split(".")[-1]
        kinds.add(dict(_ANNOTATION_KINDS).get(head, "any"))
    if kinds == {"int", "number"}:
        kinds = {"number"}
    return (kinds.pop() if len(kinds) == 1 else "any"), optional


def options_schema(
    target: Any, *, skip: Sequence[str] = (), ranges: Mapping[str, Any] | None = None
) -> dict[str, Option] | None:
    """The options ``target`` (a class or function) takes, name -> :class:`Option`, derived from
    its signature (keyword parameters after ``skip``, their annotations or defaults) and from
    ``ranges`` (default: the class's ``option_ranges``: name -> ``(low, high)`` or a tuple of
    choices).  None when it takes ``**kwargs`` (its own code checks what it accepts)."""
    try:
        params = inspect.signature(target).parameters
    except (TypeError, ValueError):
        return None
    ranges = dict(getattr(target, "option_ranges", {}) if ranges is None else ranges)
    out: dict[str, Option] = {}
    for name, p in params.items():
        if p.kind is p.VAR_KEYWORD:
            return None
        if name in ("self", *skip) or p.kind in (p.VAR_POSITIONAL, p.POSITIONAL_ONLY):
            continue
        kind, optional = _kind_of(p.annotation, p.default)
        out[name] = _with_range(Option(name, kind, optional), ranges.get(name))
    return out


def defaults_schema(defaults: Mapping[str, Any], ranges: Mapping[str, Any] | None = None) -> dict[str, Option]:
    """The schema of options declared as ``name -> default`` (weight solvers, belief samplers):
    each option's kind is its default's (None: any value)."""
    out = {}
    for name, default in defaults.items():
        kind, optional = _kind_of(inspect.Parameter.empty, default)
        out[name] = _with_range(Option(name, kind, optional), (ranges or {}).get(name))
    return out


def _with_range(option: Option, spec: Any) -> Option:
    if spec is None:
        return option
    if (
        isinstance(spec, tuple)
        and len(spec) == 2
        and all(x is None or isinstance(x, (int, float)) for x in spec)
        and option.kind in ("int", "number")
    ):
        return Option(option.name, option.kind, option.optional, spec[0], spec[1])
    return Option(option.name, option.kind, option.optional, choices=tuple(spec))


def check_options(owner: str, schema: Mapping[str, Option] | None, given: Any) -> dict[str, Any]:
    """``given`` as a dict, or a :class:`ConfigurationError`: not a mapping, an unknown key
    (listing the known ones), or a value of the wrong kind or out of range.  ``schema`` None
    (a plugin that takes ``**kwargs``) checks only that ``given`` is a mapping with string keys."""
    if not isinstance(given, Mapping):
        raise ConfigurationError(
            f"the options of {owner} must be a mapping of name -> value, got {type(given).__name__} {given!r:.60}"
        )
    bad_keys = [k for k in given if not isinstance(k, str)]
    if bad_keys:
        raise ConfigurationError(f"the options of {owner} are named by strings, got {bad_keys[0]!r}")
    if schema is None:
        return dict(given)
    check_option_names(owner, given, schema)
    for key, value in given.items():
        schema[key].check(owner, value)
    return dict(given)


def check_plugin_options(kind: str, name: str, cls: Any, options: Any, *, skip: Sequence[str] = ()) -> dict[str, Any]:
    """``options`` checked against the schema of ``cls`` (a plugin class registered as ``name``), or
    a :class:`ConfigurationError` naming the plugin: ``"domain 'pizza'"``."""
    return check_options(f"{kind} {name!r}", options_schema(cls, skip=skip), options)
