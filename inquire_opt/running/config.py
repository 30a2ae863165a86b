"""The configuration of learning experiments and campaigns (one import path for both).

- :class:`ExperimentConfig` (``inquire_opt.running.experiment_config``): every setting of a
  learning experiment on one domain condition; ``resolve()`` validates it, ``to_json`` /
  ``from_json`` carry it to workers and into run folders;
- :class:`CampaignConfig` (``inquire_opt.running.campaign_config``): conditions x agents x
  tasks x runs with shared settings, its units and the fingerprint of what determines them.

Names that plugins register (domains, agents, interaction types, belief samplers, solvers,
acquisitions, teachers) may be given as ``"package.module:Name"`` references: they travel in
the JSON, so a worker imports the same plugin.
"""

from __future__ import annotations

from inquire_opt.running.campaign_config import (
    CAMPAIGN_FORMAT,
    DEFAULTS_VERSION,
    FINGERPRINT_SCHEMA,
    CampaignConfig,
    CampaignError,
    CampaignUnit,
    Condition,
    agent_applies,
    iter_campaign_units,
)
from inquire_opt.running.experiment_config import (
    ESTIMATES,
    PERFORMANCE_MODES,
    RENAMED_KEYS,
    ExperimentConfig,
    upgrade_keys,
)

__all__ = [
    "ExperimentConfig",
    "PERFORMANCE_MODES",
    "ESTIMATES",
    "RENAMED_KEYS",
    "upgrade_keys",
    "Condition",
    "CampaignConfig",
    "CampaignUnit",
    "CampaignError",
    "agent_applies",
    "iter_campaign_units",
    "CAMPAIGN_FORMAT",
    "FINGERPRINT_SCHEMA",
    "DEFAULTS_VERSION",
]
