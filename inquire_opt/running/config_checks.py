"""The checks of an :class:`~inquire_opt.running.experiment_config.ExperimentConfig`'s values and of
the plugin options it holds, before any work starts (one option-schema layer, :mod:`inquire_opt.core.options`).

- every field has the kind its annotation says (``static_state="no"`` is not a bool, costs given as
  a list or a string are not a mapping, ``domain_options`` as a list, ``teacher_options=None``);
- ``beta`` lies in ``[0, MAX_BETA]``;
- the domain's options fit the schema derived from its constructor (known keys, kinds and the
  ranges it declares in ``option_ranges``), the teacher's those of its constructor, the belief
  sampler's and the weight solver's their declared ``options`` defaults;
- a teacher option given both inline (``noisy:beta=2``) and as ``teacher_options`` is refused.

Each refusal is one :class:`~inquire_opt.errors.ConfigurationError` line.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from inquire_opt._validate import beta_value
from inquire_opt.core.options import Option
from inquire_opt.errors import ConfigurationError

__all__ = ["check_fields", "merge_teacher_options", "lenient", "FIELD_KINDS"]

#: the kind of every field's value (None where a field also takes objects: an instance or a class)
FIELD_KINDS: dict[str, Option | None] = {
    "domain": None,  # a name, a reference, or (in Python) a Domain instance
    "agents": Option("agents", "sequence", optional=True),
    "n_trajectories": None,
    "n_weights": None,
    "n_queries": None,
    "runs": None,
    "tasks": None,
    "n_test_states": None,
    "seed": None,  # counted by positive_int in resolve()
    "beta": None,  # beta_value
    "costs": Option("costs", "mapping"),
    "static_state": Option("static_state", "bool"),
    "belief": Option("belief", "text"),
    "belief_options": Option("belief_options", "mapping"),
    "solver": Option("solver", "text"),
    "solver_options": Option("solver_options", "mapping"),
    "domain_options": Option("domain_options", "mapping"),
    "performance": Option("performance", "text"),
    "acquisition": Option("acquisition", "text"),
    "agent_options": Option("agent_options", "mapping"),
    "teacher": None,  # a name, a reference or a Teacher class
    "teacher_options": Option("teacher_options", "mapping"),
    "estimate": Option("estimate", "text"),
    "interactions": Option("interactions", "sequence", optional=True),
    "plugins": Option("plugins", "sequence"),
    "asking": Option("asking", "mapping"),
}

_HINTS = {
    "costs": " (a mapping interaction type -> cost > 1, e.g. {'preference': 10, 'binary': 5}; "
    "paper.PAPER_COSTS are the paper's)",
    "static_state": " (True or False)",
}


def check_fields(config: Any) -> None:
    """A :class:`ConfigurationError` for the first field of ``config`` whose value has the wrong kind."""
    for f in fields(config):
        option = FIELD_KINDS.get(f.name)
        value = getattr(config, f.name)
        if option is None:
            continue
        try:
            option.check("ExperimentConfig", value)
        except ConfigurationError as exc:
            raise ConfigurationError(f"{exc}{_HINTS.get(f.name, '')}") from None
        if option.kind == "sequence" and value is not None:
            bad = [v for v in value if not isinstance(v, str)]
            if bad:
                raise ConfigurationError(
                    f"ExperimentConfig option {f.name} must be a list of names, got {bad[0]!r:.40} "
                    f"in {list(value)!r:.80}"
                )
    beta_value("beta (the learner's rationality, --beta)", config.beta)


def merge_teacher_options(name: str, inline: Mapping[str, Any], options: Mapping[str, Any]) -> dict:
    """The options of teacher ``name`` given inline (``noisy:beta=2``) and as ``teacher_options``
    (``--teacher-option``), or a :class:`ConfigurationError` when both give the same key."""
    both = sorted(set(inline) & set(options))
    if both:
        shown = ", ".join(f"{k} ({inline[k]!r} inline, {options[k]!r} as an option)" for k in both)
        raise ConfigurationError(
            f"teacher {name!r}: {shown} given twice; give each option once, inline "
            f"({name}:KEY=VALUE) or with --teacher-option"
        )
    return {**inline, **dict(options)}


def lenient(schema: dict) -> dict:
    """A schema derived from defaults, with integer defaults taking any number (the plugin's own
    check says whether it needs an integer)."""
    return {k: Option(o.name, "number", o.optional, o.low, o.high) if o.kind == "int" else o for k, o in schema.items()}
