"""Interaction costs ``lambda_i`` for Eq. 10 and for the cost metric.

Eq. 10 maximises ``gain / log(lambda_i)``, which only ranks sensibly when every
``lambda_i > 1``: a cost of 1 divides by zero and a cost below 1 flips the
sign, so such costs are rejected.  The paper's costs (footnote 2) are the
preset ``"paper"``: demonstration 20, correction 15, preference 10, binary 5.
"""

from __future__ import annotations

import math
from typing import Mapping

from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_COSTS
from inquire_opt.core.interactions import INTERACTIONS

__all__ = ["PAPER_COSTS", "COST_PRESETS", "parse_costs", "validate_costs", "complete_costs", "cost_of"]

COST_PRESETS: dict[str, dict[str, float]] = {"paper": PAPER_COSTS}


def validate_costs(costs: Mapping[str, float]) -> dict[str, float]:
    """Return ``costs`` as a dict of floats after checking names and values (> 1, finite)."""
    out: dict[str, float] = {}
    for name, value in costs.items():
        if name not in INTERACTIONS:
            raise ConfigurationError(INTERACTIONS.unknown_message(name))
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ConfigurationError(f"cost of {name!r} must be a number, got {value!r}") from None
        if not math.isfinite(value) or value <= 1.0:
            raise ConfigurationError(
                f"cost of {name!r} must be finite and > 1 (Eq. 10 divides by log(cost)), got {value}"
            )
        out[name] = value
    return out


def parse_costs(spec: "str | Mapping[str, float]") -> dict[str, float]:
    """Costs from a preset name (``"paper"``), ``"name=value,..."`` or a mapping.

    Types not named in a ``"name=value"`` string keep the paper's cost; a type named
    nowhere costs its own ``default_cost`` (:func:`cost_of`).
    """
    if isinstance(spec, Mapping):
        return validate_costs(spec)
    text = str(spec).strip()
    if text in COST_PRESETS:
        return dict(COST_PRESETS[text])
    if "=" not in text:
        raise ConfigurationError(
            f"costs must be a preset ({', '.join(COST_PRESETS)}) or 'type=value,...', got {spec!r}"
        )
    costs = dict(PAPER_COSTS)
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, sep, value = part.partition("=")
        if not sep:
            raise ConfigurationError(f"cost entry {part!r} must look like 'type=value'")
        costs[name.strip()] = value.strip()  # type: ignore[assignment]
    return validate_costs(costs)


def cost_of(costs: "Mapping[str, float] | None", interaction) -> float:
    """The cost of ``interaction`` (a type or its name): the one in ``costs``, else the
    type's own ``default_cost``."""
    kind = INTERACTIONS.get(interaction) if isinstance(interaction, str) else interaction
    if costs is not None and kind.name in costs:
        return float(costs[kind.name])
    return float(kind.default_cost)


def complete_costs(costs: Mapping[str, float], names) -> dict[str, float]:
    """``costs`` with every type of ``names`` that has none given at its ``default_cost``."""
    out = dict(costs)
    for name in names:
        if name not in out:
            out[name] = cost_of(None, name)
    return out
