"""One server per study database: an OS lock on ``DB.lock`` while ``inquire-opt teach`` serves it.

Two servers on one database would each run its own thread for a session, and an answer
reaching the one that did not save the previous answer would be refused (its count of
answers is stale).  The second server is refused at start instead, told the PID and address
of the one that serves the database.  The lock is ``fcntl.flock`` (as the run folders'
:class:`~inquire_opt._io.FolderLock`): the OS releases it when the process ends, however it
ends, so a killed server leaves nothing to clean up.  Reading a database (``teach export``)
takes no lock.
"""

from __future__ import annotations

import os
from pathlib import Path

from inquire_opt._io import pid_alive
from inquire_opt.errors import ConfigurationError

__all__ = ["ServerLock"]


class ServerLock:
    """The exclusive lock of the server of ``db`` (the file ``DB.lock`` next to it); its
    holder writes ``PID address`` into it."""

    def __init__(self, db: str | os.PathLike, address: str = "") -> None:
        self.db = Path(db)
        real = self.db.resolve()  # one lock whatever path (a symbolic link, a relative one) names the database
        self.path = real.with_name(real.name + ".lock")
        self.address = address
        self._fd: int | None = None

    def acquire(self) -> ServerLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not Linux/macOS
            raise ConfigurationError(
                "the study app locks its database with fcntl.flock, which this platform lacks; run it on Linux or macOS"
            ) from None
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ConfigurationError(f"cannot create the lock {str(self.path)!r}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = self._holder(fd)
            os.close(fd)
            raise ConfigurationError(
                f"{str(self.db)!r} is served by another inquire-opt teach ({holder}; lock {self.path}); "
                "stop that server or give another --db (one server per study database)"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {self.address}\n".encode(), 0)
        self._fd = fd
        return self

    @staticmethod
    def _holder(fd: int) -> str:
        words = os.pread(fd, 300, 0).decode("utf-8", "replace").split()
        if words and words[0].isdigit() and pid_alive(int(words[0])):
            return f"PID {words[0]}" + (f", serving {words[1]}" if len(words) > 1 else "")
        return "PID unknown"

    def release(self) -> None:
        if self._fd is not None:
            import fcntl

            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> ServerLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
