"""The results store: run folders (``inquire-opt run``) and campaign folders, written so that
an interruption loses at most the unit in progress, and verified before they are resumed or
reported.

- :class:`RunFolder` (``inquire_opt.running.run_folder``): ``config.json`` with the
  fingerprint of its settings, ``records.csv``, ``units.csv`` with a checksum of every
  finished unit's records, ``times.csv`` and the AUC tables;
- :class:`CampaignFolder` (``inquire_opt.running.campaign_folder``): ``campaign.json``
  with the seal of its settings and one verified file per finished unit (its format and
  verification: ``inquire_opt.running.unit_file``);
- what both share, the integrity layer (``inquire_opt.running.integrity``): settings
  fingerprints computed from the settings (never trusted from the file) with refusals that
  name what changed, record checksums, no import of code a folder names unless the user
  names it again, a dead writer's temporary files deleted, and :func:`provenance`.

Every file is written to a temporary name ``.NAME.PID.tmp`` and renamed into place, so a
reader never sees half a file; one process writes a folder at a time (``FOLDER/.lock``),
and a report reads a folder only while no writer holds it.
"""

from __future__ import annotations

from inquire_opt.running.campaign_folder import (
    CAMPAIGN_RECORD_FIELDS,
    LEGACY_UNIT_FORMATS,
    UNIT_FORMAT,
    CampaignFolder,
    campaign_settings,
    records_checksum,
)
from inquire_opt.running.integrity import provenance
from inquire_opt.running.run_folder import RUN_STATUS_KEYS, RunFolder, RunState

__all__ = [
    "provenance",
    "RunFolder",
    "RunState",
    "CampaignFolder",
    "UNIT_FORMAT",
    "LEGACY_UNIT_FORMATS",
    "CAMPAIGN_RECORD_FIELDS",
    "records_checksum",
    "campaign_settings",
    "RUN_STATUS_KEYS",
]
