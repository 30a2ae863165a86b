"""DemPref (Palan et al. 2019), the paper's baseline: demonstrations first, then preferences
chosen by expected volume removal.  Registered in :data:`inquire_opt.learning.agent_registry.AGENTS`
as ``"dempref"`` (by reference, :data:`DEMPREF`)."""

from __future__ import annotations

from typing import Any

from inquire_opt._validate import positive_int
from inquire_opt.core.domain import Domain
from inquire_opt.core.interactions import InteractionType
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agent_options import SelectionOptions
from inquire_opt.learning.agents import DEMPREF_TYPES, AgentSpec, InquireAgent

__all__ = ["DemPrefAgent", "DEMPREF"]


class DemPrefAgent(InquireAgent):
    """DemPref (Palan et al. 2019): ``n_demonstrations`` demonstration queries first,
    then preference queries chosen by ``selection``'s acquisition (by default
    ``SelectionOptions(acquisition="volume-removal")``, expected volume removal).

    Each ``select`` asks one query from the state it is given: a demonstration
    while fewer than ``n_demonstrations`` demonstrations have been answered
    (learned) since the last ``reset``, a preference afterwards.  The belief is
    updated from all feedback, demonstrations included, as for any agent (the
    original implementation discarded its demonstrations and asked random
    pairs).  The domain must offer demonstrations and preferences.
    """

    TYPES = DEMPREF_TYPES

    def __init__(
        self,
        domain: Domain,
        *,
        n_demonstrations: int = 3,
        selection: SelectionOptions | None = None,
        name: str = "dempref",
        **options: Any,
    ) -> None:
        missing = [t for t in self.TYPES if t not in domain.interactions]
        if missing:
            raise ConfigurationError(
                f"DemPref needs demonstration and preference queries; {domain.name} does not offer {missing} "
                f"(it offers {list(domain.interactions)})"
            )
        positive_int("n_demonstrations", n_demonstrations, 0)
        if selection is None:
            selection = SelectionOptions(acquisition="volume-removal")
        super().__init__(domain, self.TYPES, selection=selection, name=name, **options)
        self.n_demonstrations = int(n_demonstrations)

    @property
    def demonstrations_answered(self) -> int:
        """Demonstrations learned since the last reset (the count ``reset`` restarts)."""
        return sum(1 for f in self.feedback if f.query.interaction == self.TYPES[0])

    def candidate_types(self) -> list[InteractionType]:
        demo, pref = self.types
        return [demo] if self.demonstrations_answered < self.n_demonstrations else [pref]


DemPrefAgent.__module__ = "inquire_opt.learning.agents"  # its public home, where it is documented (numpy's set_module)

#: the registered ``dempref`` agent
DEMPREF = AgentSpec(
    "dempref",
    DemPrefAgent.TYPES,
    False,
    "DemPref: n_demonstrations demonstrations (default 3), then preferences by volume removal",
    acquisition="volume-removal",
    factory=DemPrefAgent,
    options={"n_demonstrations": 3},
)
