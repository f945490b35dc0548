"""Campaign progress: a one-line bar on a terminal (done, failed, rate, time left), a one-line
summary otherwise."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, TextIO


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600:d}:{s % 3600 // 60:02d}:{s % 60:02d}"


@dataclass
class Progress:
    """Counts rows as they arrive. ``total`` runs in the campaign, ``already`` done before this
    invocation (--resume); ``bar`` draws the bar on ``stream`` (a terminal)."""

    total: int
    already: int
    stream: TextIO
    bar: bool
    width: int = 30
    done: int = 0
    failed: int = 0
    start: float = field(default_factory=time.perf_counter)

    def rate_per_min(self) -> float:
        """Runs finished per minute of wall-clock in this invocation."""
        elapsed = time.perf_counter() - self.start
        return 60.0 * self.done / elapsed if elapsed > 0 else 0.0

    def line(self) -> str:
        have = self.already + self.done
        frac = have / self.total if self.total else 1.0
        filled = int(round(frac * self.width))
        rate = self.rate_per_min()
        left = (self.total - have) / rate * 60.0 if rate > 0 else float("nan")
        eta = _clock(left) if left == left else "--:--:--"
        return (f"[{'#' * filled}{'.' * (self.width - filled)}] {have}/{self.total} runs, "
                f"{self.failed} failed, {rate:.1f} runs/min, ETA {eta}")

    def update(self, row: dict[str, Any]) -> None:
        self.done += 1
        self.failed += row.get("status") == "failed"
        if self.bar:
            self.stream.write("\r" + self.line())
            self.stream.flush()

    def finish(self, what: str) -> str:
        """End the bar; return the one-line summary."""
        if self.bar:
            self.stream.write("\n")
        elapsed = time.perf_counter() - self.start
        return (f"{what}: {self.already + self.done}/{self.total} runs ({self.done} now, "
                f"{self.failed} failed) in {_clock(elapsed)}, {self.rate_per_min():.1f} runs/min")
