"""Stopping rules: ending a learning run before its K queries when asking is no longer worth it.

The paper asks exactly K questions.  A rule here ends a run earlier; the experiment
(:func:`inquire_opt.running.experiment.run_unit`) checks every rule before each question
is asked and after each answer is learned, and the first that fires ends the run.  Rules
are written as text (``--stop`` on the command line, ``asking={"stop": [...]}`` in an
:class:`~inquire_opt.running.experiment_config.ExperimentConfig`):

- ``value=THRESHOLD``: stop, before asking, when the best expected value per unit cost,
  ``max_i p_i * gain_i / lambda_i`` over the types the agent considered (``gain_i`` the
  best acquisition value of type i, Eq. 9, in nats; ``p_i`` the agent's probability that
  the teacher answers type i, 1 for an agent without an answer model; ``lambda_i`` the
  type's cost), falls below ``THRESHOLD`` (nats per unit of cost);
- ``kl=THRESHOLD[,patience=P]``: stop, after an answer, when the KL divergence between
  the belief after an answer and the belief before it has stayed below ``THRESHOLD`` for
  ``P`` answered questions in a row (default 3).  Each sample set Omega (M, d) is taken as
  a Gaussian with its mean and covariance plus :data:`KL_RIDGE` times the identity, and
  ``KL(N_after || N_before)`` is in closed form (:func:`gaussian_kl`);
- ``spread=THRESHOLD[,patience=P]``: the same with the belief's spread (the mean distance
  of the samples to their mean, :attr:`Belief.spread`) below ``THRESHOLD``;
- ``budget=TOTAL``: stop, before asking, when the question would take the cumulative cost
  above ``TOTAL`` (so a run never spends more than its budget).

A skipped question changes no belief, so it neither counts towards a belief rule's patience
nor breaks it: only answered questions do.  A run that asks its K questions stops for
``"queries"``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from inquire_opt.core.types import Belief
from inquire_opt.errors import ConfigurationError

__all__ = [
    "StopRule",
    "Stopping",
    "parse_stop",
    "canonical_stops",
    "gaussian_kl",
    "STOP_KINDS",
    "KL_RIDGE",
    "DEFAULT_PATIENCE",
]

#: the kinds of rule: the value of asking per unit cost, the belief's movement (KL) and spread, the total cost
STOP_KINDS = ("value", "kl", "spread", "budget")
#: variance added to every sample covariance before the Gaussian KL (a collapsed belief is not singular)
KL_RIDGE = 1e-4
DEFAULT_PATIENCE = 3


@dataclass(frozen=True)
class StopRule:
    """One stopping rule: its ``kind`` (:data:`STOP_KINDS`), ``threshold`` and, for the
    belief rules, ``patience`` (answered questions in a row below the threshold)."""

    kind: str
    threshold: float
    patience: int = DEFAULT_PATIENCE

    def __post_init__(self) -> None:
        if self.kind not in STOP_KINDS:
            raise ConfigurationError(f"unknown stopping rule {self.kind!r}; known: {', '.join(STOP_KINDS)}")
        if (
            isinstance(self.threshold, bool)
            or not isinstance(self.threshold, (int, float))
            or not math.isfinite(self.threshold)
            or self.threshold < 0
        ):
            raise ConfigurationError(
                f"the threshold of the {self.kind} stopping rule must be a finite number >= 0, got {self.threshold!r}"
            )
        if isinstance(self.patience, bool) or not isinstance(self.patience, int) or self.patience < 1:
            raise ConfigurationError(
                f"the patience of the {self.kind} stopping rule must be an integer >= 1, got {self.patience!r}"
            )
        if self.kind in ("value", "budget") and self.patience != DEFAULT_PATIENCE:
            raise ConfigurationError(f"the {self.kind} stopping rule takes no patience (only kl and spread do)")

    @property
    def text(self) -> str:
        """The rule as ``parse_stop`` reads it."""
        extra = f",patience={self.patience}" if self.kind in ("kl", "spread") else ""
        short = f"{self.threshold:g}"
        number = short if float(short) == self.threshold else repr(float(self.threshold))  # exact
        return f"{self.kind}={number}{extra}"


def parse_stop(text: str | StopRule) -> StopRule:
    """A rule from ``"value=0.01"``, ``"kl=0.05,patience=3"``, ``"spread=0.1"`` or ``"budget=150"``."""
    if isinstance(text, StopRule):
        return text
    if not isinstance(text, str) or "=" not in text:
        raise ConfigurationError(
            f"a stopping rule looks like KIND=THRESHOLD[,patience=P] with KIND one of "
            f"{', '.join(STOP_KINDS)}, got {text!r}"
        )
    head, *rest = [p.strip() for p in text.split(",")]
    kind, _, value = head.partition("=")
    options: dict[str, Any] = {}
    for part in rest:
        key, sep, v = part.partition("=")
        if key.strip() != "patience" or not sep:
            raise ConfigurationError(f"stopping rule {text!r}: unknown part {part!r} (only patience=P)")
        try:
            options["patience"] = int(v)
        except ValueError:
            raise ConfigurationError(f"stopping rule {text!r}: patience must be an integer, got {v!r}") from None
    try:
        threshold = float(value)
    except ValueError:
        raise ConfigurationError(f"stopping rule {text!r}: the threshold {value!r} is not a number") from None
    return StopRule(kind.strip(), threshold, **options)


def canonical_stops(rules: Sequence[str | StopRule] | str | None) -> tuple[str, ...]:
    """The rules as canonical text, checked (a single string may hold one rule)."""
    if rules is None:
        return ()
    if isinstance(rules, (str, StopRule)):
        rules = [rules]
    out = tuple(parse_stop(r).text for r in rules)
    kinds = [parse_stop(r).kind for r in out]
    twice = sorted({k for k in kinds if kinds.count(k) > 1})
    if twice:
        raise ConfigurationError(f"stopping rule {twice[0]!r} given twice: {list(out)}")
    return out


def gaussian_kl(after: np.ndarray, before: np.ndarray, ridge: float = KL_RIDGE) -> float:
    """``KL(N(mu_a, S_a) || N(mu_b, S_b))`` of Gaussians fitted to two sample sets (M, d)
    (population covariance plus ``ridge * I``):
    ``0.5 [tr(S_b^-1 S_a) + (mu_b - mu_a)' S_b^-1 (mu_b - mu_a) - d + ln det S_b - ln det S_a]``."""
    a, b = np.asarray(after, dtype=float), np.asarray(before, dtype=float)
    if a.ndim != 2 or a.shape[1:] != b.shape[1:]:
        raise ConfigurationError(f"gaussian_kl needs two (M, d) sample sets of one d, got {a.shape=} {b.shape=}")
    d = a.shape[1]
    mu_a, mu_b = a.mean(axis=0), b.mean(axis=0)
    s_a = np.cov(a, rowvar=False, ddof=0).reshape(d, d) + ridge * np.eye(d)
    s_b = np.cov(b, rowvar=False, ddof=0).reshape(d, d) + ridge * np.eye(d)
    inv_b = np.linalg.inv(s_b)
    diff = mu_b - mu_a
    logdet_a, logdet_b = np.linalg.slogdet(s_a)[1], np.linalg.slogdet(s_b)[1]
    return float(0.5 * (np.trace(inv_b @ s_a) + diff @ inv_b @ diff - d + logdet_b - logdet_a))


class Stopping:
    """The stopping rules of one learning run, with their state.

    ``before(values, probability, cost, cumulative)`` is asked before a question: the best
    acquisition value per considered type (``values``), the agent's answer probability of a
    type (``probability(name)``), the cost of a type (``cost(name)``), the cost of the
    question about to be asked and the cumulative cost so far (``values`` None: a later
    question of a batch, which the value rule does not judge); ``after(belief, answered)``
    after each learned answer.  Each returns the reason to stop (the rule's kind) or None;
    ``reason`` keeps the first and ``measures`` the last value each rule saw."""

    def __init__(self, rules: Sequence[str | StopRule] | None) -> None:
        self.rules = [parse_stop(r) for r in canonical_stops(rules)]
        self.reason: str | None = None
        self.measures: dict[str, float] = {}
        self._below = {r.kind: 0 for r in self.rules}
        self._previous: Belief | None = None

    def __bool__(self) -> bool:
        return bool(self.rules)

    def start(self, belief: Belief) -> None:
        """The belief before the first question."""
        self._previous = belief

    def before(
        self,
        values: Mapping[str, float] | None,
        probability: Callable[[str], float],
        cost: Callable[[str], float],
        next_cost: float,
        cumulative: float,
    ) -> str | None:
        for rule in self.rules:
            if rule.kind == "value" and values is not None:  # None: a later question of a batch
                best = max((probability(t) * v / cost(t) for t, v in values.items()), default=-math.inf)
                self.measures["value"] = best
                if best < rule.threshold:
                    return self._stop("value")
            elif rule.kind == "budget" and cumulative + next_cost > rule.threshold:
                self.measures["budget"] = cumulative + next_cost
                return self._stop("budget")
        return None

    def after(self, belief: Belief, answered: bool) -> str | None:
        previous, self._previous = self._previous, belief
        if not answered:  # a skip changed nothing: it neither counts nor resets
            return None
        for rule in self.rules:
            if rule.kind == "kl":
                measure = gaussian_kl(belief.omega, previous.omega) if previous is not None else math.inf
            elif rule.kind == "spread":
                measure = belief.spread
            else:
                continue
            self.measures[rule.kind] = measure
            self._below[rule.kind] = self._below[rule.kind] + 1 if measure < rule.threshold else 0
            if self._below[rule.kind] >= rule.patience:
                return self._stop(rule.kind)
        return None

    def _stop(self, reason: str) -> str:
        if self.reason is None:
            self.reason = reason
        return reason
