"""Validators for option values, one place for every layer (a leaf)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from inquire_opt.errors import ConfigurationError

__all__ = [
    "positive_int",
    "finite_number",
    "check_option_names",
    "real_array",
    "real_scalar",
    "parse_options",
    "generator",
    "MAX_BETA",
    "MAX_TEACHER_BETA",
    "beta_value",
    "non_empty_path",
    "port_number",
    "sqlite_path",
    "read_bounded",
    "MAX_OPTIONS_BYTES",
]


def positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int, or a :class:`ConfigurationError` unless it is an integer >= ``minimum``
    (bools are refused: ``True`` is not a count)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ConfigurationError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def finite_number(name: str, value: Any, *, minimum: float | None = None, strict: bool = False) -> float:
    """``value`` as a float, or a :class:`ConfigurationError` unless it is a finite real number
    (``>= minimum``, or ``> minimum`` with ``strict``)."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    ok = ok and math.isfinite(value)
    if ok and minimum is not None:
        ok = value > minimum if strict else value >= minimum
    if not ok:
        bound = "" if minimum is None else f" and {'>' if strict else '>='} {minimum:g}"
        raise ConfigurationError(f"{name} must be a finite number{bound}, got {value!r}")
    return float(value)


def check_option_names(owner: str, given: Mapping[str, Any], known: Mapping[str, Any]) -> None:
    """Raise a :class:`ConfigurationError` naming every option of ``given`` not in ``known``."""
    unknown = sorted(set(given) - set(known))
    if unknown:
        listed = ", ".join(sorted(known)) or "none"
        raise ConfigurationError(f"unknown option(s) {unknown} for {owner}; known: {listed}")


def real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array, or a :class:`ConfigurationError` when it is not an array of
    real numbers: text (numpy would read ``"1.5"`` as a number), None, ragged nesting,
    complex or other objects.  A float or integer ndarray passes without a copy."""
    if isinstance(value, np.ndarray) and value.dtype.kind in "fiub":
        return value.astype(float, copy=False)
    if value is None or isinstance(value, (str, bytes)):
        raise ConfigurationError(f"{name} must be an array of real numbers, got {type(value).__name__} {value!r:.60}")
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged nesting
        raise ConfigurationError(f"{name} must be a rectangular array of real numbers: {exc}") from None
    kinds = {arr.dtype.kind} if arr.dtype.kind != "O" else {np.asarray(x).dtype.kind for x in arr.ravel()}
    bad = kinds - set("fiub")
    if bad:
        what = {"U": "text", "S": "bytes", "c": "complex numbers", "O": "objects", "M": "dates", "m": "time spans"}
        named = ", ".join(sorted(what.get(k, f"dtype kind {k!r}") for k in bad))
        raise ConfigurationError(f"{name} must be an array of real numbers, got {named} (dtype {arr.dtype})")
    return arr.astype(float)


def real_scalar(name: str, value: Any) -> Any:
    """A 0-d numpy array as its scalar; a :class:`ConfigurationError` for any other array
    (a list, or an ndarray with elements): one value is expected."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value.item()
    if isinstance(value, np.ndarray):
        raise ConfigurationError(f"{name} must be one number, got an array of shape {value.shape}")
    if isinstance(value, (list, tuple)):
        raise ConfigurationError(f"{name} must be one number, got a {type(value).__name__} of {len(value)} item(s)")
    return value


# ----------------------------------------------------------------------------- memory
_MIB = 2**20


def estimate_bytes(
    n_trajectories: int,
    n_weights: int,
    n_queries: int,
    *,
    dim: int = 8,
    runs: int = 1,
    tasks: int = 1,
    agents: int = 1,
    workers: int = 1,
    held_runs: int = 1,
    test_states: int = 0,
    trajectory_bytes: int | None = None,
    block_bytes: int = 4 * _MIB,
    record_bytes: int = 2048,
) -> dict[str, int]:
    """Bytes a learning experiment needs at its peak, by part, with their ``"total"``
    (exact integers: no overflow for absurd sizes).  N = ``n_trajectories``,
    M = ``n_weights``, K = ``n_queries``, d = ``dim``.

    Each of ``workers`` processes runs one learning run at a time and holds

    - ``gain_arrays``: the N x M reward matrix and the dense temporaries of the
      gain kernels (binary feedback's log probabilities: about 12 N x M floats);
    - ``gain_workspace``: the 6 block buffers of the blocked kernels, each at least
      one query row of N x M floats (``block_bytes`` otherwise);
    - ``pair_gains``: one gain per preference pair, N (N - 1) / 2 floats, twice;
    - ``likelihood``: the feedback rows (up to N per answer, K answers, d floats
      each) and their rewards under the M samples the belief update ascends;

    and the driver holds ``sample_sets``, the K query sample sets (N trajectories
    of ``trajectory_bytes``, default d floats) of ``held_runs`` runs, ``test_sets``, the
    sample sets of ``test_states`` test states (all tasks'), and
    ``records``, one per agent, task, run and query index 0..K.
    """
    n, m, k, d = (int(x) for x in (n_trajectories, n_weights, n_queries, dim))
    per = int(trajectory_bytes) if trajectory_bytes is not None else 8 * d
    worker = {
        "gain_arrays": 12 * 8 * n * m,
        "gain_workspace": 6 * max(int(block_bytes), 8 * n * m),
        "pair_gains": 2 * 8 * (n * (n - 1) // 2),
        "likelihood": 8 * k * n * (d + m),
    }
    parts = {key: int(workers) * value for key, value in worker.items()}
    parts["sample_sets"] = int(held_runs) * k * n * per
    if test_states:  # the tasks' test states and their sample sets (performance="samples")
        parts["test_sets"] = int(test_states) * (n * per + record_bytes)
    parts["records"] = int(agents) * int(tasks) * int(runs) * (k + 1) * int(record_bytes)
    parts["total"] = sum(parts.values())
    return parts


def physical_memory() -> int | None:
    """This machine's physical memory in bytes (None where the OS does not say)."""
    import os

    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def format_bytes(n: int) -> str:
    """``n`` bytes as a short human-readable size (1.5 GB, 12 TB)."""
    value = float(n)
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if value < 1000 or unit == "PB":
            return f"{value:.3g} {unit}"
        value /= 1000
    return f"{value:.3g} PB"


def check_memory(estimate: Mapping[str, int], *, what: str = "this configuration", available: int | None = None) -> int:
    """``estimate["total"]``, or a :class:`ConfigurationError` saying how much memory
    ``what`` needs (and its largest parts) when that is more than ``available``
    (default: the machine's physical memory; no check where it is unknown)."""
    total = int(estimate["total"])
    limit = physical_memory() if available is None else int(available)
    if limit is not None and total > limit:
        parts = sorted(((v, k) for k, v in estimate.items() if k != "total"), reverse=True)
        largest = ", ".join(f"{k.replace('_', ' ')} {format_bytes(v)}" for v, k in parts[:3] if v)
        raise ConfigurationError(
            f"{what} needs about {format_bytes(total)} of memory ({largest}), more than this machine's "
            f"{format_bytes(limit)}; lower N (--trajectories), M (--weights) or K (--queries)"
        )
    return total


def parse_options(pairs: Sequence[str], what: str) -> dict:
    """``["key=value", ...]`` -> ``{key: value}``, each value read as JSON when it parses, else as
    text; ``"@FILE"`` adds every key of the JSON object in FILE (later pairs override)."""
    out: dict = {}
    for pair in pairs:
        if pair.startswith("@"):
            out.update(_options_file(pair[1:], what))
            continue
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ConfigurationError(f"--{what}-option takes KEY=VALUE, got {pair!r}")
        try:
            out[key.strip()] = json.loads(value)
        except ValueError:
            out[key.strip()] = value
    return out


def _options_file(path: str, what: str) -> dict:
    text = read_bounded(path, f"--{what}-option @{path}")
    try:
        options = json.loads(text, object_pairs_hook=_unique_keys(f"--{what}-option @{path}"))
    except ValueError as exc:
        if isinstance(exc, ConfigurationError):
            raise
        raise ConfigurationError(f"--{what}-option @{path} is not JSON ({exc})") from None
    if not isinstance(options, dict):
        raise ConfigurationError(f"--{what}-option @{path} must hold a JSON object, got a {type(options).__name__}")
    return options


#: the most an options or costs file may hold (a JSON object of settings is a few kB)
MAX_OPTIONS_BYTES = 1 << 20


def read_bounded(path: str, what: str, limit: int = MAX_OPTIONS_BYTES) -> str:
    """The text of the regular file ``path``, or a :class:`ConfigurationError` naming ``what``:
    not a regular file (a directory, ``/dev/zero``, a pipe), unreadable, not UTF-8, or more than
    ``limit`` bytes (read no further than that)."""
    import os
    import stat

    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
            raise ConfigurationError(f"{what}: {path} is {kind}; give a JSON file")
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ConfigurationError(f"{what}: cannot read it ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise ConfigurationError(
            f"{what}: the file holds more than {format_bytes(limit)}; an options file is a small JSON object"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigurationError(f"{what}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def _unique_keys(what: str):
    def pairs(items):
        seen: dict = {}
        for key, value in items:
            if key in seen:
                raise ConfigurationError(f"{what}: the key {key!r} is given twice")
            seen[key] = value
        return seen

    return pairs


def generator(name: str, value: Any) -> np.random.Generator:
    """``value`` if it is a :class:`numpy.random.Generator`, else a :class:`ConfigurationError`
    saying what to pass (every draw comes from a passed generator: no global or implicit seeding)."""
    if isinstance(value, np.random.Generator):
        return value
    raise ConfigurationError(
        f"{name} must be a numpy.random.Generator (e.g. numpy.random.default_rng(seed)), "
        f"got {type(value).__name__} {value!r:.40}"
    )


#: the largest finite rationality beta accepted: beyond it the rewards beta * phi . w of ordinary
#: features leave the range where choice probabilities are computed without overflow (and every
#: answer is as deterministic as at beta = 1e6 anyway)
MAX_BETA = 1e6
#: the largest finite beta of a simulated teacher's Boltzmann answers (answered stably up to about
#: 1e300 on the built-in domains; near the float maximum the rewards overflow)
MAX_TEACHER_BETA = 1e100


def beta_value(name: str, value: Any, *, infinite: bool = False) -> float:
    """A rationality ``beta`` in ``[0, MAX_BETA]`` (or ``inf`` with ``infinite``, a noise-free
    teacher), else a :class:`ConfigurationError` naming ``name``."""
    ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, float, np.integer, np.floating))
    ok = ok and not math.isnan(value) and value >= 0 and (value <= MAX_BETA or (infinite and value == math.inf))
    if not ok:
        allowed = f"[0, {MAX_BETA:g}]" + (" or inf (noise-free)" if infinite else "")
        raise ConfigurationError(
            f"{name} must be a number in {allowed}, got {value!r:.40}: larger betas make "
            "every answer deterministic and overflow the choice probabilities"
        )
    return float(value)


def port_number(value: Any) -> int:
    """A TCP port 0 .. 65535 (0: any free port) from a number or its text, else a
    :class:`ConfigurationError` (usable as an argparse ``type``: it raises ValueError too)."""
    try:
        port = int(str(value).strip()) if not isinstance(value, int) or isinstance(value, bool) else value
    except ValueError:
        port = None
    if port is None or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ConfigurationError(f"a port is an integer 0 .. 65535 (0: any free port), got {value!r:.40}")
    return port


def sqlite_path(value: Any, *, must_exist: bool = False) -> str:
    """A path for an SQLite database: not empty, not a directory, and when the file exists it
    is an SQLite database (its 16-byte header) or empty; else a :class:`ConfigurationError`."""
    import os

    text = str(value) if value is not None else ""
    if not text.strip():
        raise ConfigurationError("the database path is empty; give a file name such as study.sqlite")
    if os.path.isdir(text):
        raise ConfigurationError(f"the database {text} is a directory; give a file name inside it")
    if os.path.exists(text):
        if not os.path.isfile(text):
            raise ConfigurationError(f"the database {text} is not a regular file")
        try:
            with open(text, "rb") as fh:
                header = fh.read(16)
        except OSError as exc:
            raise ConfigurationError(f"the database {text} cannot be read ({exc.strerror or exc})") from None
        if header and header != b"SQLite format 3\x00":
            raise ConfigurationError(
                f"{text} is not an SQLite database (it holds other data); give a new file name or an SQLite file"
            )
    elif must_exist:
        raise ConfigurationError(f"the database {text} does not exist")
    return text


def non_empty_path(name: str, value: Any) -> str:
    """``value`` as a path, or a :class:`ConfigurationError` when it is empty or blank."""
    if value is None or not str(value).strip():
        raise ConfigurationError(f"{name} is empty; give a folder name (or leave the option out for the default)")
    return str(value)
