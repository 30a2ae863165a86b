"""The order of conditions and agents in every table and figure.

- agents: the paper's (:data:`inquire_opt.paper.PAPER_AGENTS`: INQUIRE variants,
  DemPref, the single-type agents), then any others by name;
- conditions: domains in the paper's order (parameter_estimation, lds, lander,
  pizza; then any others by name), within a domain its stateless condition, then
  its two state variants, then any other name.  The AUC tables put the
  static-state variant first, as the columns of the paper's Fig. 4 do
  (``static_first=True``); the figures put the changing-state panel first.

This module draws nothing (no matplotlib), so the tables can use it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_AGENTS, PAPER_CONDITIONS

__all__ = ["DOMAIN_ORDER", "order_agents", "order_conditions", "condition_key", "select"]

#: domain part of the condition names, in the paper's order (Fig. 4 columns, then pizza)
DOMAIN_ORDER = tuple(dict.fromkeys(domain.replace("-", "_") for domain, _ in PAPER_CONDITIONS))

_VARIANTS = ("changing", "static")


def condition_key(condition: str, *, static_first: bool = False) -> tuple:
    """Sort key of a condition name: (domain rank, domain, variant rank, name)."""
    domain, variant = condition, ""
    for v in _VARIANTS:
        if condition.endswith("_" + v):
            domain, variant = condition[: -len(v) - 1], v
    variants = ("", "static", "changing") if static_first else ("", "changing", "static")
    rank = DOMAIN_ORDER.index(domain) if domain in DOMAIN_ORDER else len(DOMAIN_ORDER)
    return (rank, domain, variants.index(variant), condition)


def order_conditions(conditions: Iterable[str], *, static_first: bool = False) -> list[str]:
    """The distinct ``conditions``: parameter_estimation first, then each domain changing-state
    then static-state (static-state first with ``static_first``, the paper's column order)."""
    return sorted(set(conditions), key=lambda c: condition_key(c, static_first=static_first))


def order_agents(agents: Iterable[str]) -> list[str]:
    """The distinct ``agents``: INQUIRE variants, DemPref, the single-type agents, then any others by name."""
    known = {a: i for i, a in enumerate(PAPER_AGENTS)}
    return sorted(set(agents), key=lambda a: (known.get(a, len(known)), a))


def select(
    have: Iterable[tuple[str, str]],
    conditions: Sequence[str] | None,
    agents: Sequence[str] | None,
    *,
    require_agents: bool = True,
) -> tuple[list[str], list[str]]:
    """(conditions, agents) to draw from the (condition, agent) pairs in ``have``: all of them in
    figure order by default, else the ones asked for, in the order asked; an unknown condition
    raises, an unknown agent raises unless ``require_agents`` is false (then it is dropped)."""
    pairs = list(have)
    have_c = order_conditions(c for c, _ in pairs)
    have_a = order_agents(a for _, a in pairs)
    if conditions is None:
        conds = have_c
    else:
        conds = list(dict.fromkeys(conditions))
        unknown = [c for c in conds if c not in have_c]
        if unknown:
            raise ConfigurationError(f"condition(s) {unknown} not in the records; have {have_c}")
    if agents is None:
        ags = have_a
    else:
        ags = list(dict.fromkeys(agents))
        unknown = [a for a in ags if a not in have_a]
        if unknown and require_agents:
            raise ConfigurationError(f"agent(s) {unknown} not in the records; have {have_a}")
        ags = [a for a in ags if a in have_a]
    return conds, ags
