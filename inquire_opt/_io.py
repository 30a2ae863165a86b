"""File helpers shared by the running and reporting layers (a leaf).

- :func:`atomic_write_text` / :func:`atomic_write_bytes`: write beside the target under
  the temporary name ``.NAME.PID.tmp`` and rename into place;
- :func:`temp_file_parts` / :func:`pid_alive`: recognise such a temporary file and tell
  whether its writer still runs (so a clean-up never deletes a live writer's file);
- :class:`FolderLock`: one writer per folder, an OS lock (``fcntl.flock``) on
  ``FOLDER/.lock``, which holds the holder's PID;
- :func:`csv_text` / :func:`read_csv`: records as CSV and back.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from inquire_opt.errors import ConfigurationError

__all__ = [
    "atomic_write",
    "check_inside",
    "atomic_write_text",
    "atomic_write_bytes",
    "csv_text",
    "read_csv",
    "jsonable",
    "temp_file_parts",
    "pid_alive",
    "FolderLock",
    "LOCK_NAME",
]

#: the lock file inside a folder that a run or campaign writes
LOCK_NAME = ".lock"
_TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>[1-9]\d*)\.tmp$")


def jsonable(x: Any) -> Any:
    """``json.dumps``'s ``default``: arrays as lists, sets sorted."""
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, (set, frozenset)):
        return sorted(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary name beside ``path`` (``.NAME.PID.tmp``), flush it
    to disk, and rename it into place: a reader sees the old file or the new one."""
    atomic_write(path, lambda fh: fh.write(data))


def atomic_write(path: Path, write) -> None:
    """``write(fh)`` into a binary temporary file beside ``path`` (``.NAME.PID.tmp``, with the
    process's ordinary file mode), flushed to disk and renamed into place; on any failure the
    temporary file is removed.  The one atomic writer of the project (records, tables, figures)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write_bytes` of ``text`` in UTF-8."""
    atomic_write_bytes(path, text.encode("utf-8"))


def temp_file_parts(name: str) -> tuple[str, int] | None:
    """``(NAME, PID)`` of a temporary file name ``.NAME.PID.tmp`` written by
    :func:`atomic_write_bytes`, else None."""
    m = _TMP.match(name)
    return (m.group("name"), int(m.group("pid"))) if m else None


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists (a process of another user counts as alive)."""
    if pid <= 0:
        return True  # not a process id we wrote: never treat it as dead
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


class FolderLock:
    """An exclusive OS lock on ``FOLDER/.lock`` (``fcntl.flock``, released when the
    process ends, however it ends).  The holder writes its PID into the file, so a
    second process is told who holds the folder."""

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not Linux/macOS
            raise ConfigurationError(
                "inquire-opt locks its result folders with fcntl.flock, which this platform lacks; "
                "run it on Linux or macOS"
            ) from None
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ConfigurationError(f"cannot write in {str(self.folder)!r}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _holder(fd)
            os.close(fd)
            raise ConfigurationError(
                f"{str(self.folder)!r} is in use by another inquire-opt process ({holder}, lock file "
                f"{self.path}); wait for it to end, or stop it, before writing into this folder"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self._fd = fd
        return self

    @contextlib.contextmanager
    def shared(self) -> Iterator[None]:
        """Within the block, hold a shared lock for reading: refused (a
        :class:`ConfigurationError` naming the writer) while a writer holds the folder; readers
        do not exclude each other, and a writer cannot start meanwhile.  A folder that no writer
        ever locked (no ``.lock``, e.g. published results) is read without a lock."""
        import fcntl

        try:
            fd = os.open(self.path, os.O_RDONLY)
        except OSError:  # no lock file (or no folder: the reader's own check names it)
            yield
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            holder = _holder(fd)
            os.close(fd)
            raise ConfigurationError(
                f"{str(self.folder)!r} is in use by another inquire-opt process ({holder}) that is writing it; "
                "read it when that process has ended"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    def release(self) -> None:
        if self._fd is not None:
            import fcntl

            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def _holder(fd: int) -> str:
    """Who holds the lock on ``fd``: the PID its writer wrote, when that process still runs."""
    text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    if text.isdigit() and pid_alive(int(text)):
        return f"PID {text}"
    return "a process reading it, such as inquire-opt report" if text else "PID unknown"


def csv_text(rows: Sequence[Mapping], fields: Sequence[str]) -> str:
    """CSV of ``rows`` with columns ``fields`` (others dropped); floats by ``repr`` so
    they read back exactly, ``None`` as an empty cell."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    return buf.getvalue()


def read_csv(path: str | os.PathLike) -> list[dict]:
    """Rows of a CSV file as dicts of strings (the inverse of :func:`csv_text`); a file
    that is not UTF-8 CSV is a :class:`ConfigurationError` naming it."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            return list(csv.DictReader(fh))
    except UnicodeDecodeError as exc:
        raise ConfigurationError(
            f"{path} is not UTF-8 text (byte {exc.start}); not a records file of inquire-opt"
        ) from None
    except csv.Error as exc:
        raise ConfigurationError(f"{path} is not a readable CSV file ({exc})") from None
    except OSError as exc:
        raise ConfigurationError(f"cannot read {path}: {exc.strerror or exc}") from None


def check_inside(root: Path, path: Path) -> Path:
    """``path`` if it resolves (symbolic links followed) inside ``root``; else a ``ValueError``
    naming both: a folder's derived files are never written through a link that leaves it."""
    root_real, real = Path(root).resolve(), Path(path).resolve()
    if real != root_real and root_real not in real.parents:
        raise ValueError(f"{str(path)!r} leads outside {str(root)!r} (to {str(real)!r}); refusing to write through it")
    return path
