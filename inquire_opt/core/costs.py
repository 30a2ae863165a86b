"""Interaction costs ``lambda_i`` for Eq. 10 and for the cost metric.

Eq. 10 maximises ``gain / log(lambda_i)``, which only ranks sensibly when every
``lambda_i > 1``: a cost of 1 divides by zero and a cost below 1 flips the
sign, so such costs are rejected.  The paper's costs (footnote 2) are the
preset ``"paper"``: demonstration 20, correction 15, preference 10, binary 5.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from inquire_opt.core.interactions import INTERACTIONS, InteractionType
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_COSTS

__all__ = [
    "PAPER_COSTS",
    "COST_PRESETS",
    "parse_costs",
    "validate_costs",
    "complete_costs",
    "cost_of",
    "read_costs",
    "fit_costs",
]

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


def parse_costs(spec: str | Mapping[str, float]) -> dict[str, float]:
    """Costs from a preset name (``"paper"``), ``"name=value,..."``, ``"@FILE.json"``
    (:func:`read_costs`) or a mapping.

    Types not named in a ``"name=value"`` string keep the paper's cost; a type named
    nowhere costs its own ``default_cost`` (:func:`cost_of`).
    """
    if isinstance(spec, Mapping):
        return validate_costs(spec)
    text = str(spec).strip()
    if text.startswith("@"):
        return read_costs(text[1:])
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


def cost_of(costs: Mapping[str, float] | None, interaction: str | InteractionType) -> float:
    """The cost of ``interaction`` (a type or its name): the one in ``costs``, else the
    type's own ``default_cost``."""
    kind = INTERACTIONS.get(interaction) if isinstance(interaction, str) else interaction
    if costs is not None and kind.name in costs:
        return float(costs[kind.name])
    return float(kind.default_cost)


def complete_costs(costs: Mapping[str, float], names: Iterable[str]) -> dict[str, float]:
    """``costs`` with every type of ``names`` that has none given at its ``default_cost``."""
    out = dict(costs)
    for name in names:
        if name not in out:
            out[name] = cost_of(None, name)
    return out


def read_costs(path: str | Path) -> dict[str, float]:
    """Costs from a JSON file: a ``{type: cost}`` object, or one with a ``"costs"`` object (the
    ``costs.json`` that ``inquire-opt teach export`` fits from a study's answer times, :func:`fit_costs`).
    Types the file does not name keep the paper's cost."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigurationError(f"cannot read the costs file {str(path)!r}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ConfigurationError(f"the costs file {str(path)!r} is not JSON: {exc}") from None
    if isinstance(data, Mapping) and isinstance(data.get("costs"), Mapping):
        data = data["costs"]
    if not isinstance(data, Mapping):
        raise ConfigurationError(
            f"the costs file {str(path)!r} holds a {type(data).__name__}, not a {{type: cost}} object"
        )
    return validate_costs({**PAPER_COSTS, **data})


def fit_costs(seconds: Mapping[str, Sequence[float]], *, mean_cost: float | None = None) -> dict[str, float]:
    """Per-type costs from answer times: each type's median seconds, scaled so that the costs'
    mean is ``mean_cost`` (default: the mean of the paper's costs of those types, so a budget
    keeps the paper's scale), ratios kept.  ``seconds``: type -> the seconds of its answers.
    Raises when a type has no finite positive time or a cost comes out at or below 1."""
    medians = {}
    for name, values in seconds.items():
        times = [float(v) for v in values if v is not None and math.isfinite(float(v)) and float(v) > 0]
        if not times:
            raise ConfigurationError(f"no answer time > 0 of type {name!r} to fit its cost from")
        medians[name] = float(
            sorted(times)[len(times) // 2]
            if len(times) % 2
            else 0.5 * sum(sorted(times)[len(times) // 2 - 1 : len(times) // 2 + 1])
        )
    if not medians:
        raise ConfigurationError("no answer times to fit costs from")
    if mean_cost is None:
        mean_cost = sum(cost_of(PAPER_COSTS, name) for name in medians) / len(medians)
    scale = mean_cost / (sum(medians.values()) / len(medians))
    return validate_costs({name: m * scale for name, m in medians.items()})
