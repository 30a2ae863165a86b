"""The machinery the checkers share: :class:`ContractError`, :class:`CheckReport`, named rules."""

from __future__ import annotations

import dataclasses
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from inquire_opt.errors import InquireError

__all__ = ["ContractError", "CheckReport"]


class ContractError(InquireError, AssertionError):
    """A plugin broke a rule of its contract; the message names the checker, the plugin and the rule."""


@dataclass
class CheckReport:
    """What a checker verified: ``rules`` passed, in order; ``skipped`` as ``"rule: reason"``."""

    checker: str
    subject: str
    rules: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def __iter__(self):
        return iter(self.rules)

    def __len__(self) -> int:
        return len(self.rules)

    def __contains__(self, rule: object) -> bool:
        return rule in self.rules

    def __str__(self) -> str:
        lines = [f"{self.checker}({self.subject}): {len(self.rules)} rule(s) passed in {self.seconds:.2f} s"]
        lines += [f"  ok   {r}" for r in self.rules] + [f"  skip {s}" for s in self.skipped]
        return "\n".join(lines)


class _Broken(Exception):
    """Raised inside a rule to break it with a message."""


class _Rules:
    """Runs named rules; any exception inside a rule becomes a :class:`ContractError`."""

    def __init__(self, checker: str, subject: Any) -> None:
        name = subject if isinstance(subject, str) else getattr(subject, "name", None)
        label = type(subject).__name__ if not isinstance(subject, str) else subject
        if isinstance(name, str) and not isinstance(subject, str):
            label = f"{label} {name!r}"
        self.report = CheckReport(checker, label)
        self._t0 = time.perf_counter()

    @contextmanager
    def rule(self, name: str):
        try:
            yield
        except ContractError:
            raise
        except _Broken as exc:
            raise self.error(name, str(exc)) from None
        except Exception as exc:  # noqa: BLE001 - any failure inside a rule breaks it
            raise self.error(name, f"{type(exc).__name__}: {exc}") from exc
        if name not in self.report.rules:
            self.report.rules.append(name)

    def error(self, rule: str, detail: str) -> ContractError:
        return ContractError(f"{self.report.checker}({self.report.subject}): rule {rule!r} broken: {detail}")

    def skip(self, rule: str, reason: str) -> None:
        self.report.skipped.append(f"{rule}: {reason}")

    def done(self) -> CheckReport:
        self.report.seconds = time.perf_counter() - self._t0
        return self.report


def _require(condition: Any, detail: str) -> None:
    if not condition:
        raise _Broken(detail)


def _same(a: Any, b: Any) -> bool:
    """Structural equality for states, answers and trajectories (arrays compared exactly)."""
    if a is b:
        return True
    if isinstance(a, (np.ndarray, np.generic, int, float, complex)) or isinstance(b, (np.ndarray, np.generic)):
        try:
            return bool(np.array_equal(np.asarray(a), np.asarray(b)))
        except (TypeError, ValueError):
            return False
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    try:
        return bool(np.all(a == b))
    except Exception:  # noqa: BLE001
        return False


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def _unit(rng: np.random.Generator, rows: int, d: int) -> np.ndarray:
    x = rng.standard_normal((rows, d))
    return x / np.linalg.norm(x, axis=1, keepdims=True)
