"""A dependency-free progress bar for long runs, on stderr.

On a terminal it redraws one line; elsewhere (logs, CI) it prints a line at
every tenth of the work and at least every ``interval`` seconds, so a log
shows progress without flooding.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


def _clock(seconds: float) -> str:
    seconds = int(max(0, seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    def __init__(
        self, total: int, label: str = "", *, stream: TextIO | None = None, enabled: bool = True, interval: float = 30.0
    ) -> None:
        self.total = max(1, int(total))
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.done = 0
        self.start = time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_decile = -1
        self._last_line = self.start
        self.interval = interval
        self.status = ""

    def advance(self, n: int = 1, status: str | None = None) -> None:
        self.done = min(self.total, self.done + n)
        if status is not None:
            self.status = status
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        remaining = (self.total - self.done) / rate if rate > 0 else float("nan")
        frac = self.done / self.total
        eta = _clock(remaining) if remaining == remaining else "--:--"
        text = f"{self.label} {self.done}/{self.total} {frac:4.0%} elapsed {_clock(elapsed)} left {eta} {self.status}"
        if self.tty:
            width = 24
            bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
            self.stream.write(f"\r[{bar}] {text}\x1b[K")
            if self.done == self.total:
                self.stream.write("\n")
        else:
            decile = int(frac * 10)
            now = time.perf_counter()
            if decile != self._last_decile or now - self._last_line >= self.interval:
                self._last_decile = decile
                self._last_line = now
                self.stream.write(text + "\n")
        self.stream.flush()
