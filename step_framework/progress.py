"""A dependency-free progress display: episodes done, ETA and running success rate."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from .types import EpisodeResult


def clock(seconds: float) -> str:
    """``m:ss`` or ``h:mm:ss`` of a duration, rounded to the second (elapsed times and ETAs)."""
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes:02d}:{secs:02d}"


class Progress:
    """Redraws one line on a terminal; prints one line per episode elsewhere (logs, CI)."""

    def __init__(
        self,
        total: int,
        previous: list[EpisodeResult] | None = None,
        stream: TextIO | None = None,
        enabled: bool = True,
    ) -> None:
        previous = previous or []
        self.total = total
        self.done = len(previous)
        self.successes = sum(int(r.success) for r in previous)
        self.counted = len(previous)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.interactive = enabled and self.stream.isatty()
        self._start = time.monotonic()
        self._new_this_run = 0

    def line(self, last: EpisodeResult | None = None) -> str:
        width = 24
        fraction = self.done / self.total if self.total else 1.0
        bar = "#" * int(width * fraction) + "-" * (width - int(width * fraction))
        elapsed = time.monotonic() - self._start
        remaining = self.total - self.done
        eta = elapsed / self._new_this_run * remaining if self._new_this_run else 0.0
        sr = 100.0 * self.successes / self.counted if self.counted else 0.0
        text = f"[{bar}] {self.done}/{self.total} SR {sr:5.1f}% elapsed {clock(elapsed)} ETA {clock(eta)}"
        if last is not None and not self.interactive:
            outcome = "error" if last.error else ("success" if last.success else "fail")
            text += f" | {last.episode_id}: {outcome} ({last.stop_reason}, {last.steps} steps, {last.duration_s:.1f}s)"
        return text

    def update(self, result: EpisodeResult) -> None:
        self.done += 1
        self._new_this_run += 1
        self.counted += 1
        self.successes += int(result.success)
        if not self.enabled:
            return
        if self.interactive:
            self.stream.write("\r" + self.line(result))
        else:
            self.stream.write(self.line(result) + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.interactive:
            self.stream.write("\n")
            self.stream.flush()
