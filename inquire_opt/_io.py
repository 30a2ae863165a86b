"""File helpers shared by the running and reporting layers (a leaf)."""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

__all__ = ["atomic_write_text", "csv_text", "read_csv", "jsonable"]


def jsonable(x: Any) -> Any:
    """``json.dumps``'s ``default``: arrays as lists, sets sorted."""
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, (set, frozenset)):
        return sorted(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to a temporary name beside ``path`` (``.NAME.PID.tmp``), flush it
    to disk, and rename it into place: a reader sees the old file or the new one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def csv_text(rows: Sequence[Mapping], fields: Sequence[str]) -> str:
    """CSV of ``rows`` with columns ``fields`` (others dropped); floats by ``repr`` so
    they read back exactly, ``None`` as an empty cell."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def read_csv(path: "str | os.PathLike") -> list[dict]:
    """Rows of a CSV file as dicts of strings (the inverse of :func:`csv_text`)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))
