"""Kinds of question: the paper's four of Table 1 and two more, each one unit in its own module.

Every type is an :class:`InteractionType` (``inquire_opt.core.interactions.base``):
its math (query space and order over the N sampled trajectories T, choice space,
response log probabilities from the shared reward matrix ``R = beta * Phi @ Omega.T``
(N, M), the implication ``(c+, c-)`` of an answer) and its hooks (default cost, fast gain
kernel, the oracle's and the noisy teacher's answers, a person's widget and terminal
prompt, record columns), each with a generic default for a finite choice set.  The
paper's four override the hooks with the paper's behaviour; nothing outside their own
modules names them.  Types are found by name through :data:`INTERACTIONS` (or a
``"package.module:Class"`` reference); registering a new type needs no edit anywhere else.
"""

from __future__ import annotations

from typing import Any

from inquire_opt.core.interactions.base import SAMPLE_PURPOSES, FeedbackContext, InteractionType, purpose_key
from inquire_opt.core.interactions.binary import Binary
from inquire_opt.core.interactions.correction import Correction, correction_candidates
from inquire_opt.core.interactions.demonstration import Demonstration
from inquire_opt.core.interactions.preference import Preference
from inquire_opt.core.interactions.ranking import Ranking
from inquire_opt.core.interactions.weak_preference import WeakPreference
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import Registry, instance_of

__all__ = [
    "InteractionType",
    "FeedbackContext",
    "Demonstration",
    "Preference",
    "Correction",
    "Binary",
    "WeakPreference",
    "Ranking",
    "INTERACTIONS",
    "PAPER_INTERACTIONS",
    "get_interaction",
    "register_interaction",
    "correction_candidates",
    "purpose_key",
]


def _as_interaction(obj: Any, reference: str) -> InteractionType:
    """What an interaction-type reference names: an instance, or a class to instantiate.
    The type is also registered under its own ``name`` (queries, costs and teachers
    know types by name)."""
    kind: InteractionType = instance_of(InteractionType)(obj, reference)
    if kind.name not in INTERACTIONS:
        INTERACTIONS.register(kind.name, kind)
    elif INTERACTIONS._entries.get(kind.name) == reference:
        return kind  # an entry point of the type's own name, being resolved now (looking it up would recurse)
    registered = INTERACTIONS.get(kind.name)
    return registered if type(registered) is type(kind) else kind


INTERACTIONS: Registry[InteractionType] = Registry(
    "interaction type", group="inquire_opt.interactions", coerce=_as_interaction
)


def _add_purposes(interaction: InteractionType) -> None:
    for purpose, key in dict(interaction.sample_purposes).items():
        known = SAMPLE_PURPOSES.setdefault(str(purpose), int(key))
        if known != int(key):
            raise ConfigurationError(
                f"the {interaction.name} type's sample purpose {purpose!r} has seed key {key}, "
                f"but {known} is registered for it"
            )


def register_interaction(interaction: InteractionType, *, replace: bool = False) -> None:
    """Add an interaction type instance to :data:`INTERACTIONS` under its ``name``."""
    if not isinstance(interaction, InteractionType):
        raise ConfigurationError(f"register_interaction takes an InteractionType instance, got {interaction!r:.80}")
    default_cost = getattr(interaction, "default_cost", None)
    if not isinstance(default_cost, (int, float)) or not default_cost > 1.0:
        raise ConfigurationError(
            f"the {interaction.name} type's default_cost must be a number > 1 (Eq. 10 divides "
            f"by its log), got {default_cost!r}"
        )
    _add_purposes(interaction)
    INTERACTIONS.register(interaction.name, interaction, replace=replace)


#: the paper's four kinds of question (Table 1), in the order of its tables
PAPER_INTERACTIONS = tuple(cls() for cls in (Demonstration, Preference, Correction, Binary))
for _interaction in (*PAPER_INTERACTIONS, WeakPreference(), Ranking()):
    register_interaction(_interaction)


def get_interaction(name: str) -> InteractionType:
    """The registered interaction type called ``name``."""
    kind = INTERACTIONS.get(name)
    _add_purposes(kind)
    return kind
