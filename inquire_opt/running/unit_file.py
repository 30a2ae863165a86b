"""One finished unit's file in a campaign folder, ``units/CONDITION/AGENT-tT-rR.json``: its
format, the checksum of its records, and its verification.

A unit file holds ``format`` (:data:`UNIT_FORMAT`), ``campaign`` (the fingerprint of the
campaign it belongs to), ``unit`` (its condition, agent, task and run), ``records``,
``timing`` and ``checksum``, the sha256 of the records' canonical JSON
(:func:`records_checksum`).  :func:`unit_problem` says what is wrong with one read back: not
a unit file, another campaign's or another unit's, incomplete (query indices not exactly
0..K, unless a stopping rule ended it), a record of another unit, an impossible value (a
distance outside [0, 1], a negative or non-finite cost), or a failed checksum.  Files of
:data:`LEGACY_UNIT_FORMATS` carry no checksum and are read without one.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

from inquire_opt._io import jsonable
from inquire_opt.running.config import CampaignUnit
from inquire_opt.running.records import RECORD_FIELDS
from inquire_opt.running.run_folder import stopped

__all__ = ["UNIT_FORMAT", "LEGACY_UNIT_FORMATS", "records_checksum", "unit_body", "unit_problem"]

UNIT_FORMAT = "inquire-opt unit v2"
#: unit files of earlier versions, still read (they carry no checksum)
LEGACY_UNIT_FORMATS = ("inquire-opt unit v1",)


def records_checksum(records: Any) -> str:
    """sha256 of the canonical JSON of a unit's records (sorted keys, no spaces)."""
    text = json.dumps(records, sort_keys=True, separators=(",", ":"), default=jsonable)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def unit_body(fingerprint: str, unit: CampaignUnit, records: list[dict], timing: dict) -> dict[str, Any]:
    """The JSON object of ``unit``'s file in the campaign ``fingerprint``: its records as they read
    back (the checksum's input) and its timing."""
    records = json.loads(json.dumps(records, default=jsonable))
    return {
        "format": UNIT_FORMAT,
        "campaign": fingerprint,
        "unit": asdict(unit),
        "checksum": records_checksum(records),
        "records": records,
        "timing": timing,
    }


def unit_problem(body: Any, unit: CampaignUnit, fingerprint: str, n_queries: int) -> str | None:
    """What is wrong with ``body``, a unit file's JSON read back, as the file of ``unit`` of the campaign
    ``fingerprint`` with K = ``n_queries`` (see the module docstring); None for a sound unit."""
    if not isinstance(body, dict) or body.get("format") not in (UNIT_FORMAT, *LEGACY_UNIT_FORMATS):
        return "is not an inquire-opt unit file"
    if body.get("campaign") != fingerprint:
        return f"belongs to another campaign (fingerprint {body.get('campaign')})"
    if body.get("unit") != asdict(unit):
        return f"holds unit {body.get('unit')}, not {asdict(unit)}"
    records = body.get("records")
    if not isinstance(records, list) or not records or not isinstance(body.get("timing"), dict):
        return "is incomplete"
    if not all(isinstance(r, dict) for r in records):
        return "holds records that are not JSON objects"
    missing = sorted({f for r in records for f in RECORD_FIELDS if f not in r})
    if missing:
        return f"lacks record fields {missing}"
    queries, expected = [r["query"] for r in records], list(range(n_queries + 1))
    if queries != expected and not (queries == expected[: len(queries)] and stopped(records[-1])):
        return f"is incomplete: query indices {[r['query'] for r in records]}, expected 0..{n_queries}"
    own = {"condition": unit.condition, "agent": unit.agent, "task": unit.task, "run": unit.run}
    for r in records:
        wrong = {k: r[k] for k, v in own.items() if k in r and r[k] != v}
        if wrong:
            return f"holds a record of another unit ({wrong})"
    for r in records:
        bad = _impossible(r)
        if bad:
            return f"holds an impossible record at query {r.get('query')}: {bad}"
    if body["format"] == UNIT_FORMAT and body.get("checksum") != records_checksum(records):
        return "fails its checksum (its records were changed after they were written)"
    return None


#: record values and the interval each must lie in (None: the value may be missing)
_BOUNDS = {
    "distance": (0.0, 1.0),
    "distance_mean": (0.0, 1.0),
    "distance_fit": (0.0, 1.0),
    "cost": (0.0, math.inf),
    "cumulative_cost": (0.0, math.inf),
}


def _impossible(record: Mapping) -> str | None:
    """What is impossible in a record (a distance outside [0, 1], a negative or non-finite cost), else None."""
    for key, (low, high) in _BOUNDS.items():
        value = record.get(key)
        if value is None and key != "distance":
            continue
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or not low <= value <= high
        ):
            return f"{key}={value!r} (it lies in [{low:g}, {high:g}])"
    return None
