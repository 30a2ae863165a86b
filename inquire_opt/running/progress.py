"""A dependency-free progress bar for long runs, on stderr, with a time remaining
that is learned from the work already done.

On a terminal it redraws one line; elsewhere (logs, CI) it prints a line at
every tenth of the work and at least every ``interval`` seconds, so a log
shows progress without flooding.

Time remaining: without a plan, from the count of steps (every step assumed to
cost the same).  With a plan (:meth:`Progress.plan`: the key of every step still
to do, e.g. ``(condition, agent)`` for a campaign's learning runs) and the
measured seconds of each finished step (``advance(key=..., seconds=...)``),
it is the sum over the remaining steps of their expected cost
(:class:`StepCosts`), divided by the number of steps that run at once
(``parallel``).  A campaign's learning runs differ by a factor of 100 in cost
(a Lunar Lander correction run against a parameter-estimation preference run),
so the count of steps says little about the time left.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Hashable, Iterable
from typing import TextIO

__all__ = ["Progress", "StepCosts"]


def _clock(seconds: float) -> str:
    seconds = int(max(0, seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class StepCosts:
    """Expected seconds of a step from the steps finished so far.

    A key is a tuple ``(group, kind)`` -- for a learning run ``(condition, agent)``,
    for preparation ``("prepare task", domain)`` -- or any hashable.  The expected
    cost of a key is the mean of its finished steps; for a key not seen yet, a
    two-factor model ``cost(g, k) = G_g * K_k`` fitted (in log space) to the seen
    means when both its group and its kind have been seen; else the mean of its
    group, else of its kind, else of every step; ``None`` before any step finished.
    :meth:`learned` tells whether a key's cost comes from its own steps.
    """

    def __init__(self) -> None:
        self._sum: dict = defaultdict(float)
        self._n: Counter = Counter()
        self._fit: tuple[dict, dict] | None = None

    def observe(self, key: Hashable, seconds: float) -> None:
        if seconds is None or not math.isfinite(seconds) or seconds < 0:
            return
        self._sum[key] += float(seconds)
        self._n[key] += 1
        self._fit = None

    def learned(self, key: Hashable) -> bool:
        return self._n[key] > 0

    def _means(self) -> dict:
        return {k: self._sum[k] / self._n[k] for k in self._n if self._n[k]}

    @staticmethod
    def _parts(key: Hashable) -> tuple:
        return (key[0], key[1]) if isinstance(key, tuple) and len(key) == 2 else (key, None)

    def _factors(self) -> tuple[dict, dict]:
        """Log factors of the two-factor model, by alternating least squares on the seen means."""
        if self._fit is None:
            logs = {self._parts(k): math.log(max(v, 1e-6)) for k, v in self._means().items()}
            g = {a: 0.0 for a, _ in logs}
            f = {b: 0.0 for _, b in logs}
            for _ in range(20):
                for a in g:
                    vals = [v - f[b] for (x, b), v in logs.items() if x == a]
                    g[a] = sum(vals) / len(vals)
                for b in f:
                    vals = [v - g[a] for (a, y), v in logs.items() if y == b]
                    f[b] = sum(vals) / len(vals)
            self._fit = (g, f)
        return self._fit

    def expected(self, key: Hashable) -> float | None:
        if self._n[key]:
            return self._sum[key] / self._n[key]
        means = self._means()
        if not means:
            return None
        group, kind = self._parts(key)
        g, f = self._factors()
        if group in g and kind in f:
            return math.exp(g[group] + f[kind])
        for part, index in ((group, 0), (kind, 1)):
            same = [v for k, v in means.items() if self._parts(k)[index] == part]
            if same:
                return sum(same) / len(same)
        return sum(means.values()) / len(means)


class Progress:
    """A progress line: ``advance()`` after every step (see the module docstring)."""

    def __init__(
        self,
        total: int,
        label: str = "",
        *,
        stream: TextIO | None = None,
        enabled: bool = True,
        interval: float = 30.0,
        parallel: int = 1,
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
        self.parallel = max(1, int(parallel))
        self.costs = StepCosts()
        self._remaining: Counter | None = None

    def plan(self, keys: Iterable[Hashable], *, parallel: int | None = None) -> None:
        """The keys of the steps still to do (one per step, repeats allowed); the total
        becomes the steps done so far plus these.  ``parallel``: steps that run at once."""
        self._remaining = Counter(keys)
        self.total = max(1, self.done + sum(self._remaining.values()))
        if parallel is not None:
            self.parallel = max(1, int(parallel))

    def remaining_seconds(self) -> tuple[float, bool]:
        """(expected seconds left, whether every remaining step's cost is learned from
        its own key); NaN when nothing is known yet."""
        elapsed = time.perf_counter() - self.start
        if self._remaining is None:  # no plan: by the count of steps
            rate = self.done / elapsed if elapsed > 0 else 0.0
            return ((self.total - self.done) / rate if rate > 0 else float("nan")), False
        total, sure = 0.0, True
        for key, n in self._remaining.items():
            if n <= 0:
                continue
            cost = self.costs.expected(key)
            if cost is None:
                return float("nan"), False
            total += n * cost
            sure = sure and self.costs.learned(key)
        return total / self.parallel, sure

    def advance(
        self, n: int = 1, status: str | None = None, *, key: Hashable = None, seconds: float | None = None
    ) -> None:
        """``n`` steps done; with a plan, ``key`` names the step and ``seconds`` its measured cost."""
        self.done = min(self.total, self.done + n)
        if status is not None:
            self.status = status
        if key is not None:
            if seconds is not None:
                self.costs.observe(key, seconds)
            if self._remaining is not None and self._remaining[key] > 0:
                self._remaining[key] -= n
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        remaining, sure = self.remaining_seconds()
        frac = self.done / self.total
        eta = (
            "--:--" if remaining != remaining else _clock(remaining) + ("" if sure or self._remaining is None else "?")
        )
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
