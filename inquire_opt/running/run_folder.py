"""The folder of one ``inquire-opt run``: written unit by unit, verified before it is resumed or reported.

Layout::

    .lock           the writer's lock (fcntl.flock) and PID: one writer per folder
    config.json     the resolved configuration, its fingerprint (``fingerprint``,
                    ``fingerprint_keys``: :func:`inquire_opt.running.integrity.seal`) and the run's status
    records.csv     one row per (condition, agent, task, run, query): :mod:`inquire_opt.running.records`
    units.csv       one row per finished unit: wall time, teacher statistics and ``records_sha256``,
                    the checksum of the unit's rows in records.csv
    times.csv       one row per query: the seconds of its selection and its update
    auc.csv, auc.md the AUC tables

Every file is written under a temporary name and renamed into place; records.csv and then
units.csv are rewritten after every finished unit, so a unit counts as finished once
units.csv lists it.  :meth:`RunFolder.verify` reads a folder back for a resume or a report
and refuses, with a message naming the file and the unit, a folder whose settings changed
(the fingerprint), whose units.csv lists a unit the run does not have or records.csv
lacks, whose records of a finished unit are incomplete or fail their checksum, or whose
files are not files.  A folder written before checksums existed (no ``records_sha256``,
no ``fingerprint_keys``) is checked for its structure only, and sealed at its next write.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from inquire_opt._io import LOCK_NAME, FolderLock, atomic_write_text, csv_text, read_csv
from inquire_opt._validate import positive_int
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.integrity import (
    check_folder_imports,
    check_sealed,
    create_empty,
    provenance,
    read_object,
    remove_dead_temp_files,
    rows_checksum,
    seal,
)
from inquire_opt.running.records import QUERY_FIELDS, RECORD_FIELDS, TIME_FIELDS, VALUE_PREFIX, time_rows, unit_rows

__all__ = [
    "RunFolder",
    "RunState",
    "RUN_STATUS_KEYS",
    "RUN_FILES",
    "CHECKSUM_FIELD",
    "stopped",
    "portable_name",
    "default_folder",
]

#: a run of characters outside the portable file-name set (POSIX's: letters, digits, ``.``, ``_``, ``-``)
_NOT_PORTABLE = re.compile(r"[^A-Za-z0-9._-]+")


def portable_name(text: str) -> str:
    """``text`` as a file name every file system and shell takes: each run of characters outside
    ASCII letters, digits, ``-``, ``_`` and ``.`` becomes one ``-`` (``"mylab:Reach"`` ->
    ``"mylab-Reach"``, ``"pkg.mod:Env v2"`` -> ``"pkg.mod-Env-v2"``), without a leading or trailing
    ``-`` or ``.`` (so no hidden file and no option-like name); ``"run"`` if nothing is left."""
    return _NOT_PORTABLE.sub("-", str(text)).strip("-.") or "run"


def default_folder(stem: str, now: datetime | None = None) -> str:
    """The folder a command writes when no ``--out`` is given: ``runs/STEM-YYYYmmdd-HHMMSS``, the
    stem made :func:`portable_name` (a folder of an earlier version, with a ``:`` in its name, is
    still read and resumed by the path it has)."""
    return str(Path("runs") / f"{portable_name(stem)}-{(now or datetime.now()):%Y%m%d-%H%M%S}")


#: keys of config.json that are not settings: the run's status and the folder's own records
RUN_STATUS_KEYS = ("status", "provenance", "wall_seconds", "finished_units", "fingerprint", "fingerprint_keys")
#: the files a run folder writes (a dead writer's ``.NAME.PID.tmp`` of these is deleted on resume)
RUN_FILES = ("config.json", "records.csv", "units.csv", "times.csv", "auc.csv", "auc.md")
#: the column of units.csv with the checksum of the unit's records
CHECKSUM_FIELD = "records_sha256"
_UNIT_KEYS = ("agent", "task", "run")
_HINT = "the folder is left untouched: restore the file, or start a new run (--out)"


#: the columns a unit's records may carry beyond RECORD_FIELDS and QUERY_FIELDS: why it stopped, its
#: batches, the query states it chose among, its per-type betas (checksummed from checksum version 2)
UNIT_EXTRA_FIELDS = (
    "stop",
    "betas",
    "batch",
    "batch_set",
    "state_index",
    "state_candidates",
    "state_summary",
    "state_summary_mean",
)
#: the prefix of a version-2 checksum in units.csv (one without it covers the version-1 columns)
CHECKSUM_V2 = "v2:"


def _covered_v1(column: str) -> bool:
    """The columns the checksums of version 1 covered (folders written before the stop column was covered)."""
    return column == "condition" or column in RECORD_FIELDS or column in QUERY_FIELDS or column.startswith(VALUE_PREFIX)


def _covered(column: str) -> bool:
    """Whether a records.csv column is one the tool writes (a user's own column is not checksummed)."""
    return _covered_v1(column) or column in UNIT_EXTRA_FIELDS


def unit_checksum(rows: Sequence[Mapping]) -> str:
    """The checksum units.csv keeps of a unit's rows as read back from records.csv (version 2)."""
    return CHECKSUM_V2 + rows_checksum(rows, _covered)


def checksum_matches(rows: Sequence[Mapping], stored: str) -> bool:
    """Whether ``rows`` match ``stored``, a version-2 checksum or one of version 1 (over fewer columns)."""
    if stored.startswith(CHECKSUM_V2):
        return unit_checksum(rows) == stored
    return rows_checksum(rows, _covered_v1) == stored


def stopped(record: Mapping) -> bool:
    """Whether ``record``, a unit's last, says a stopping rule ended the unit before K queries."""
    return str(record.get("stop") or "") not in ("", "queries")


def _key(row: Mapping) -> tuple[str, str, str]:
    return tuple(str(row.get(k)) for k in _UNIT_KEYS)  # type: ignore[return-value]


@dataclass
class RunState:
    """What :meth:`RunFolder.verify` read: the records of the finished units (strings, file
    order), their units.csv rows, their times.csv rows, and whether every unit had a checksum."""

    records: list[dict] = field(default_factory=list)
    timings: list[dict] = field(default_factory=list)
    times: list[dict] = field(default_factory=list)
    checksummed: bool = True


class RunFolder:
    """A results folder.  ``create`` refuses a folder that already holds files and
    locks the folder until :meth:`close` (or the process ends)."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.lock: FolderLock | None = None
        self._checksums: dict[tuple[str, str, str], str] = {}

    @classmethod
    def create(cls, path: str | os.PathLike) -> RunFolder:
        folder = cls(path)
        folder.lock = create_empty(folder.path, "choose another --out")
        return folder

    @classmethod
    def open(cls, path: str | os.PathLike) -> RunFolder:
        """An existing run folder (``inquire-opt run --resume``), locked until :meth:`close`; a
        dead writer's temporary files are deleted."""
        folder = cls(path)
        if not (folder.path / "config.json").is_file():
            if folder.path.is_dir() and [p.name for p in folder.path.iterdir()] == [LOCK_NAME]:
                raise ConfigurationError(
                    f"{str(folder.path)!r} holds no run yet (only the lock of an attempt that "
                    f"wrote nothing): start the run there with --out {folder.path}"
                )
            raise ConfigurationError(f"{str(folder.path)!r} has no config.json: it is not a run folder to resume")
        folder.lock = FolderLock(folder.path).acquire()
        remove_dead_temp_files(folder.path, folder._writes)
        return folder

    def _writes(self, target: Path) -> bool:
        rel = target.relative_to(self.path).as_posix()
        return rel in RUN_FILES or rel.startswith("figures/")

    def close(self) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None

    # ---- the configuration
    def read_config(self) -> dict:
        """``config.json`` as written by :meth:`write_config`; a corrupt one is a :class:`ConfigurationError`."""
        return read_object(self.path / "config.json", ConfigurationError, "a run configuration")

    def settings(self, *, plugins: Collection[str] | None = ()) -> dict:
        """The run's settings (config.json without its status keys), verified: they still give
        the fingerprint stored beside them (a folder written before fingerprints: unchecked),
        and they name no module to import beyond ``plugins`` (the user's ``--plugin``
        modules; ``None`` trusts the folder)."""
        saved = self.read_config()
        settings = {k: v for k, v in saved.items() if k not in RUN_STATUS_KEYS}
        where = str(self.path / "config.json")
        check_folder_imports([settings], plugins, where)
        if "fingerprint_keys" in saved or "fingerprint" in saved:
            check_sealed(settings, saved.get("fingerprint_keys"), saved.get("fingerprint"), where)
        return settings

    def write_config(self, config: Mapping, status: str) -> None:
        settings = {k: v for k, v in config.items() if k not in RUN_STATUS_KEYS}
        body = {**config, "status": status, **seal(settings), "provenance": provenance()}
        atomic_write_text(self.path / "config.json", json.dumps(body, indent=2, default=str) + "\n")

    # ---- records and units
    def write_records(self, records: Sequence[Mapping], fields: Sequence[str]) -> None:
        text = csv_text(records, fields)
        atomic_write_text(self.path / "records.csv", text)
        groups: dict[tuple[str, str, str], list[dict]] = {}
        for row in csv.DictReader(io.StringIO(text)):  # the rows as a reader will see them
            groups.setdefault(_key(row), []).append(row)
        self._checksums = {k: unit_checksum(rows) for k, rows in groups.items()}

    def write_units(self, units: Sequence[Mapping], earlier_times: Sequence[Mapping] = ()) -> None:
        """``units.csv`` (one row per unit, with the checksum of its records as last written by
        :meth:`write_records`) and ``times.csv`` (one row per query: ``earlier_times``, rows read
        back from a resumed folder, then those of ``units``)."""
        rows = unit_rows(units)
        for row in rows:
            row.pop(CHECKSUM_FIELD, None)
            if _key(row) in self._checksums:
                row[CHECKSUM_FIELD] = self._checksums[_key(row)]
        fields = list(dict.fromkeys(k for u in rows for k in u)) or ["agent", "task", "run", "seconds"]
        atomic_write_text(self.path / "units.csv", csv_text(rows, fields))
        times = [*earlier_times, *time_rows(units)]
        keys = [k for k in ("condition", "agent", "task", "run") if any(k in t for t in times)]
        atomic_write_text(self.path / "times.csv", csv_text(times, [*keys, *TIME_FIELDS]))

    def read_records(self) -> list[dict]:
        return read_csv(self.path / "records.csv")

    def _table(self, name: str, *, required: bool = False, why: str = "") -> list[dict] | None:
        path = self.path / name
        if not path.exists() and not path.is_symlink():
            if required:
                raise ConfigurationError(f"{path} is missing, but {why}; {_HINT}")
            return None
        if not path.is_file():
            raise ConfigurationError(f"{path} is not a file; {_HINT}")
        rows = read_csv(path)
        lacking = [k for k in _UNIT_KEYS if rows and k not in rows[0]]
        if lacking:
            raise ConfigurationError(f"{path} is damaged: it has no {', '.join(lacking)} column; {_HINT}")
        return rows

    def verify(self, settings: Mapping[str, Any], *, exact: bool = True) -> RunState:
        """The finished units of the run with ``settings`` (see the module docstring), or a
        :class:`ConfigurationError` naming what is wrong; nothing is changed.  ``exact`` (a
        resume): every unit is one of the run's and holds queries 0..K; otherwise (a report, which
        also reads folders of people's sessions) a unit's queries run 0..k for some k <= K.  A unit
        a stopping rule ended (its last record's ``stop``) holds queries 0..k, k <= K, either way."""
        agents = [str(a) for a in settings.get("agents") or ()]
        k, tasks, runs = (
            positive_int(f"{n} of {self.path / 'config.json'}", settings.get(n, d))
            for n, d in (("n_queries", 20), ("tasks", 1), ("runs", 10))
        )
        done = self._finished_units(agents, tasks, runs, exact=exact)
        if not done:
            return RunState()
        what = f"units.csv lists {len(done)} finished unit(s)"
        rows = self._table("records.csv", required=True, why=what) or []
        groups: dict[tuple[str, str, str], list[dict]] = {}
        for row in rows:
            groups.setdefault(_key(row), []).append(row)
        for key, unit in done.items():
            self._check_unit_records(key, unit, groups.get(key, []), k, exact=exact)
        state = RunState(
            records=[r for r in rows if _key(r) in done],
            timings=list(done.values()),
            checksummed=all(u.get(CHECKSUM_FIELD) for u in done.values()),
        )
        state.times = [t for t in (self._table("times.csv") or []) if _key(t) in done]
        return state

    def _finished_units(
        self, agents: Sequence[str], tasks: int, runs: int, *, exact: bool
    ) -> dict[tuple[str, str, str], dict]:
        """(agent, task, run) -> its units.csv row, for every unit units.csv lists (none without the
        file); a unit listed twice, or (``exact``) one the run does not have, is refused."""
        done: dict[tuple[str, str, str], dict] = {}
        for row in self._table("units.csv") or []:
            key = _key(row)
            if exact and (
                key[0] not in agents or key[1] not in map(str, range(tasks)) or key[2] not in map(str, range(runs))
            ):
                raise ConfigurationError(
                    f"{self.path / 'units.csv'} lists unit agent={key[0]} task={key[1]} run={key[2]}, which this run "
                    f"does not have (agents {agents}, tasks 0..{tasks - 1}, runs 0..{runs - 1}); {_HINT}"
                )
            if key in done:
                raise ConfigurationError(f"{self.path / 'units.csv'} lists unit {'/'.join(key)} twice; {_HINT}")
            done[key] = row
        return done

    def _check_unit_records(
        self, key: tuple[str, str, str], unit: Mapping, mine: Sequence[Mapping], k: int, *, exact: bool
    ) -> None:
        """Refuse the records.csv rows ``mine`` of the finished unit ``key`` (its units.csv row:
        ``unit``) when there are none, a query index is not a number, the queries are not 0..K
        (0..k for a stopped unit, or without ``exact``), or they fail the unit's checksum."""
        name = f"agent={key[0]} task={key[1]} run={key[2]}"
        if not mine:
            raise ConfigurationError(
                f"{self.path / 'records.csv'} holds no records of unit {name}, which units.csv "
                f"lists as finished; {_HINT}"
            )
        queries = [r.get("query") for r in mine]
        bad = [q for q in queries if not (isinstance(q, str) and q.isdigit())]
        if bad:
            raise ConfigurationError(
                f"{self.path / 'records.csv'}: a record of unit {name} has query={bad[0]!r}, "
                f"which is not a number; {_HINT}"
            )
        expected = [str(q) for q in range(k + 1)]
        if queries != expected and not (queries == expected[: len(queries)] and (stopped(mine[-1]) or not exact)):
            raise ConfigurationError(
                f"{self.path / 'records.csv'} holds incomplete records of the finished unit "
                f"{name} (queries {queries}, expected 0..{k}); {_HINT}"
            )
        stored = unit.get(CHECKSUM_FIELD)
        if stored and not checksum_matches(mine, str(stored)):
            raise ConfigurationError(
                f"{self.path / 'records.csv'}: the records of unit {name} fail their checksum "
                f"(they were changed after they were written); {_HINT}"
            )
