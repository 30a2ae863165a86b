"""Validators for option values, one place for every layer (a leaf)."""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from inquire_opt.errors import ConfigurationError

__all__ = ["positive_int", "finite_number", "check_option_names"]


def positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int, or a :class:`ConfigurationError` unless it is an integer >= ``minimum``
    (bools are refused: ``True`` is not a count)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ConfigurationError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite_number(name: str, value: Any, *, minimum: float | None = None, strict: bool = False) -> float:
    """``value`` as a float, or a :class:`ConfigurationError` unless it is a finite real number
    (``>= minimum``, or ``> minimum`` with ``strict``)."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    ok = ok and math.isfinite(value)
    if ok and minimum is not None:
        ok = value > minimum if strict else value >= minimum
    if not ok:
        bound = "" if minimum is None else f" and {'>' if strict else '>='} {minimum:g}"
        raise ConfigurationError(f"{name} must be a finite number{bound}, got {value!r}")
    return float(value)


def check_option_names(owner: str, given: Mapping[str, Any], known: Mapping[str, Any]) -> None:
    """Raise a :class:`ConfigurationError` naming every option of ``given`` not in ``known``."""
    unknown = sorted(set(given) - set(known))
    if unknown:
        listed = ", ".join(sorted(known)) or "none"
        raise ConfigurationError(f"unknown option(s) {unknown} for {owner}; known: {listed}")
