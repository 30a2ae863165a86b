"""The options of asking only what is worth it: stopping rules and batches, as one setting.

:class:`~inquire_opt.running.experiment_config.ExperimentConfig` carries them as ``asking``, a
mapping with the keys

- ``stop``: a list of stopping rules (:mod:`inquire_opt.learning.stopping`; ``--stop``);
- ``batch``: B, the questions asked before each update (``--batch``; 1, the paper's);
- ``batch_method``: ``"greedy"`` (the default) or ``"conditional"``
  (:mod:`inquire_opt.learning.batch`; ``--batch-method``);
- ``batch_scenarios``: fantasised answer sets per conditional step (``--batch-scenarios``).

Every agent of the experiment asks by them.  :func:`asking_options` checks a mapping and
returns it canonical, without the keys at their paper defaults, so that an experiment
at the paper's behaviour (no stopping, B = 1) has ``asking == {}`` and keeps its
configuration fingerprint.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.stopping import canonical_stops

__all__ = ["AskingOptions", "asking_options", "check_batch", "BATCH_METHODS", "DEFAULT_SCENARIOS", "ASKING_KEYS"]

BATCH_METHODS = ("greedy", "conditional")
#: fantasised answer sets per conditional step
DEFAULT_SCENARIOS = 2
ASKING_KEYS = ("stop", "batch", "batch_method", "batch_scenarios")


def check_batch(size: Any, method: Any, scenarios: Any = DEFAULT_SCENARIOS) -> tuple[int, str, int]:
    """``(size, method, scenarios)`` checked: B >= 1, a method of :data:`BATCH_METHODS`, scenarios >= 1."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ConfigurationError(f"the batch size B must be an integer >= 1, got {size!r}")
    if method not in BATCH_METHODS:
        raise ConfigurationError(f"batch method must be one of {', '.join(BATCH_METHODS)}, got {method!r}")
    if isinstance(scenarios, bool) or not isinstance(scenarios, (int, np.integer)) or scenarios < 1:
        raise ConfigurationError(f"batch scenarios must be an integer >= 1, got {scenarios!r}")
    return int(size), str(method), int(scenarios)


@dataclass(frozen=True)
class AskingOptions:
    """The checked asking options (defaults: the paper's: no stopping rule, B = 1)."""

    stop: tuple[str, ...] = ()
    batch: int = 1
    batch_method: str = "greedy"
    batch_scenarios: int = DEFAULT_SCENARIOS

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any] | None) -> AskingOptions:
        options = dict(options or {})
        unknown = sorted(set(options) - set(ASKING_KEYS))
        if unknown:
            raise ConfigurationError(f"unknown asking option(s) {unknown}; known: {', '.join(ASKING_KEYS)}")
        stop = canonical_stops(options.get("stop"))
        batch, method, scenarios = check_batch(
            options.get("batch", 1),
            options.get("batch_method", "greedy"),
            options.get("batch_scenarios", DEFAULT_SCENARIOS),
        )
        return cls(stop, batch, method, scenarios)

    def to_mapping(self) -> dict[str, Any]:
        """The options that differ from the paper's defaults (``{}`` at the paper's behaviour)."""
        out: dict[str, Any] = {}
        if self.stop:
            out["stop"] = list(self.stop)
        if self.batch != 1:
            out.update(batch=self.batch, batch_method=self.batch_method)
            if self.batch_method == "conditional" and self.batch_scenarios != DEFAULT_SCENARIOS:
                out["batch_scenarios"] = self.batch_scenarios
        return out


def asking_options(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """``options`` checked and canonical: :meth:`AskingOptions.to_mapping` (raises
    :class:`ConfigurationError` naming a bad key or value)."""
    if options is not None and not isinstance(options, Mapping):
        raise ConfigurationError(f"asking options are a mapping (stop, batch, ...), got {options!r}")
    return AskingOptions.from_mapping(options).to_mapping()
