"""Integrity of results folders: what a run or campaign folder is trusted with.

A folder is data that an earlier process wrote.  Before a resume adds to it or a report
draws from it, the store checks it with the helpers here, the same way for run folders
(:mod:`inquire_opt.running.run_folder`) and campaign folders
(:mod:`inquire_opt.running.campaign_folder`):

- **the settings' fingerprint**: beside its settings, a folder's configuration file keeps
  ``fingerprint_keys`` (setting -> a short sha256 of that setting's canonical JSON) and
  ``fingerprint`` (the sha256 of those), computed from the settings when the folder is
  written (:func:`seal`).  A reader recomputes them from the settings it reads, never trusts
  them, and refuses a folder whose settings changed since, naming every changed setting
  (:func:`check_sealed`);
- **checksums of records**: :func:`rows_checksum` over a run folder's rows of one unit (its
  ``units.csv`` keeps one per unit); campaign unit files carry their own;
- **imports**: a folder may not make the tool import code.  The plugin modules and the
  ``"package.module:Name"`` references it names are imported only when the user names the
  module again (``--plugin MODULE``) or trusts the folder (``--trust-folder-plugins``):
  :func:`check_folder_imports`;
- **leftovers**: :func:`remove_dead_temp_files` deletes a dead writer's ``.NAME.PID.tmp``
  (never a live writer's, never a file the folder does not write).

Folders written before a check existed carry no fingerprint keys or checksums: they are
read as before (their structure checked) and sealed at their next write.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from inquire_opt._io import LOCK_NAME, FolderLock, jsonable, pid_alive, temp_file_parts
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import is_reference

__all__ = [
    "seal",
    "settings_keys",
    "settings_fingerprint",
    "check_sealed",
    "rows_checksum",
    "named_modules",
    "check_folder_imports",
    "remove_dead_temp_files",
    "read_object",
    "create_empty",
    "os_message",
    "TRUST_HINT",
]

#: how a refusal tells the user to load a folder's plugins
TRUST_HINT = "--trust-folder-plugins"


def _canonical_text(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=jsonable)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def settings_keys(settings: Mapping[str, Any]) -> dict[str, str]:
    """Setting -> the first 12 hex digits of the sha256 of its value's canonical JSON."""
    return {str(k): _sha(_canonical_text(v))[:12] for k, v in settings.items()}


def settings_fingerprint(keys: Mapping[str, str]) -> str:
    """The fingerprint of a :func:`settings_keys` mapping (16 hex digits)."""
    return _sha(_canonical_text(dict(keys)))[:16]


def seal(settings: Mapping[str, Any]) -> dict[str, Any]:
    """``{"fingerprint": ..., "fingerprint_keys": ...}`` of ``settings`` as they read back
    from JSON (what a reader will recompute them from)."""
    keys = settings_keys(json.loads(json.dumps(dict(settings), default=str)))
    return {"fingerprint": settings_fingerprint(keys), "fingerprint_keys": keys}


def _shown(value: Any) -> str:
    text = json.dumps(value, default=str)
    return text if len(text) <= 80 else text[:77] + "..."


def check_sealed(
    settings: Mapping[str, Any], keys: Any, fingerprint: Any, where: str, error: type[Exception] = ConfigurationError
) -> None:
    """Raise ``error`` unless ``settings`` still give the ``keys`` and ``fingerprint`` stored
    beside them; the message names every setting that changed (with its value now)."""
    if (
        not isinstance(keys, Mapping)
        or not all(isinstance(v, str) for v in keys.values())
        or settings_fingerprint(keys) != fingerprint
    ):
        raise error(
            f"{where}: its fingerprint record (fingerprint, fingerprint_keys) was changed after it was "
            "written, so its settings cannot be checked; restore the file, or start a new folder"
        )
    now = settings_keys(settings)
    changed = sorted(k for k in set(now) | set(keys) if now.get(k) != keys.get(k))
    if changed:
        what = ", ".join(f"{k} (now {_shown(settings[k])})" if k in settings else f"{k} (removed)" for k in changed)
        raise error(
            f"{where} was changed after it was written: {what} no longer match its fingerprint "
            f"{fingerprint}, and its finished units were made with the settings it had; restore them, "
            "or start a new folder"
        )


def rows_checksum(rows: Sequence[Mapping[str, Any]], covered: Callable[[str], bool]) -> str:
    """sha256 of a unit's rows as read back from CSV (strings), over the columns ``covered``
    says the tool writes; an empty cell counts as absent, so a column added later (empty in
    earlier rows) changes no checksum, and a column a user added is not covered."""
    canon = [{k: v for k, v in r.items() if isinstance(k, str) and covered(k) and v not in ("", None)} for r in rows]
    return _sha(_canonical_text(canon))[:32]


#: settings that name plugins (registered names or "package.module:Name" references)
_NAME_KEYS = ("domain", "agents", "interactions", "teacher", "solver", "belief", "acquisition")
#: settings whose values are handed to plugins, which import what a "package.module:name" value names
#: (a gymnasium domain's ``features``, an environment id ``module:Env-v0``)
_OPTION_KEYS = ("domain_options", "teacher_options", "solver_options", "belief_options", "agent_options")
_OPTION_REFERENCE = re.compile(r"^(?P<module>[A-Za-z_]\w*(\.[A-Za-z_]\w*)*):[A-Za-z_][\w.\-]*$")


def _option_modules(value: Any) -> list[str]:
    if isinstance(value, str):
        m = _OPTION_REFERENCE.match(value)
        return [m.group("module")] if m else []
    if isinstance(value, Mapping):
        return [x for v in value.values() for x in _option_modules(v)]
    if isinstance(value, (list, tuple)):
        return [x for v in value for x in _option_modules(v)]
    return []


def named_modules(settings: Mapping[str, Any]) -> list[str]:
    """The modules that building ``settings`` would import: its ``plugins``, the module of every
    ``"package.module:Name"`` reference among its names, and every such value in its options."""
    plugins = settings.get("plugins")
    modules = [str(m) for m in plugins] if isinstance(plugins, (list, tuple)) else []
    for key in _NAME_KEYS:
        value = settings.get(key)
        for name in value if isinstance(value, (list, tuple)) else [value]:
            if is_reference(name):
                modules.append(name.partition(":")[0])
    for key in _OPTION_KEYS:
        modules += _option_modules(settings.get(key))
    return list(dict.fromkeys(modules))


def check_folder_imports(settings: Iterable[Mapping[str, Any]], allowed: Collection[str] | None, where: str) -> None:
    """Refuse when ``settings`` (read from the folder ``where``) name a module that is not yet
    imported and not in ``allowed`` (the user's ``--plugin`` modules); ``allowed=None``
    trusts the folder."""
    if allowed is None:
        return
    missing = [m for s in settings for m in named_modules(s) if m not in allowed and m not in sys.modules]
    missing = list(dict.fromkeys(missing))
    if missing:
        again = " ".join(f"--plugin {m}" for m in missing)
        raise ConfigurationError(
            f"{where} names plugin module(s) {missing}, which were not imported: a folder is data, so the code it "
            f"names is imported only when you name it again: add {again} (or {TRUST_HINT} to import every module "
            "the folder names)"
        )


def remove_dead_temp_files(folder: Path, writes: Callable[[Path], bool]) -> list[Path]:
    """Delete every ``.NAME.PID.tmp`` under ``folder`` whose target ``writes(target)`` says the
    folder's writer makes and whose writer (PID) is dead; returns the deleted paths."""
    removed = []
    for path in sorted(Path(folder).rglob(".*.tmp")):
        parts = temp_file_parts(path.name)
        if parts is None or not path.is_file() or not writes(path.parent / parts[0]) or pid_alive(parts[1]):
            continue
        try:
            path.unlink()
            removed.append(path)
        except OSError:
            pass
    return removed


def os_message(exc: OSError) -> str:
    return exc.strerror or str(exc)


def read_object(path: Path, error: type[Exception], kind: str, note: str = "") -> dict:
    """The JSON object in ``path``; else ``error``: unreadable or corrupt, or not ``kind``."""
    try:
        body = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise error(f"{path} is unreadable or corrupt ({type(exc).__name__}){note}") from None
    if not isinstance(body, dict):
        raise error(f"{path} is not {kind} (a JSON {type(body).__name__}){note}")
    return body


def _only_leftovers(path: Path) -> bool:
    """Whether ``path`` holds nothing but the tool's own ``.lock`` (left by an attempt that wrote nothing)."""
    return all(p.name == LOCK_NAME and p.is_file() for p in path.iterdir())


def create_empty(path: Path, hint: str) -> FolderLock:
    """Create ``path`` (or take it empty: nothing but an earlier attempt's ``.lock``) and lock it; refuses a folder with files, before and after taking
    the lock (two processes starting on one folder: one wins)."""
    if path.exists() and (not path.is_dir() or not _only_leftovers(path)):
        what = "is a file" if not path.is_dir() else "exists and is not empty"
        raise ConfigurationError(f"output folder {str(path)!r} {what}; {hint}")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigurationError(f"cannot create output folder {str(path)!r}: {os_message(exc)}") from None
    lock = FolderLock(path).acquire()
    if not _only_leftovers(path):
        lock.release()
        raise ConfigurationError(f"output folder {str(path)!r} exists and is not empty; {hint}")
    return lock


def provenance() -> dict:
    """What produced a folder: inquire-opt's version and git commit (when it runs from a
    checkout), Python and the key libraries' versions (read from their metadata, nothing
    imported), the machine's core count and platform."""
    import platform
    import subprocess
    from importlib import metadata

    def version(dist: str) -> str | None:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return None

    out = {
        "inquire_opt": version("inquire-opt"),
        "python": platform.python_version(),
        "packages": {d: version(d) for d in _KEY_PACKAGES},
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "executable": sys.executable,
    }
    source = Path(__file__).resolve().parents[2]  # the checkout, when running from one
    try:
        if not (source / ".git").exists():
            return out
        commit = subprocess.run(
            ["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if commit.returncode == 0:
            dirty = subprocess.run(
                ["git", "-C", str(source), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                timeout=5,
            )
            out["git_commit"] = commit.stdout.strip()
            out["git_dirty"] = bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass  # not a checkout, or no git: the version says what ran
    return out


#: distributions whose versions determine the records
_KEY_PACKAGES = ("numpy", "casadi", "cvxpy", "clarabel", "control", "gymnasium", "box2d", "joblib")
