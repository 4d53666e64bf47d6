"""The timing helper the benchmark scripts share (run them as ``python benchmarks/<name>.py``)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


#: The clocks the benchmarks' ``--clock`` chooses from: the wall clock, or this process's CPU time
#: (all its threads), which on a machine shared with other jobs does not count waiting for a core.
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}


def timed(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(median, p90) wall milliseconds of ``fn`` over ``repeats`` calls, after one warm-up call."""
    fn()
    samples = []
    for _ in range(repeats):
        started = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - started) * 1000.0)
    samples.sort()
    return statistics.median(samples), samples[min(len(samples) - 1, int(0.9 * len(samples)))]


class Parts:
    """Time per named part of a program, each call counted once: a timed call made inside another
    timed call counts to the inner part only (the outer part gets its own, exclusive, time).

    ``clock`` is ``time.perf_counter`` (wall) or ``time.process_time`` (this process's CPU time)."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.totals: dict[str, float] = {}
        self._inner: list[float] = []  # per open call: the time its timed callees took

    def wrap(self, fn: Callable[..., Any], part: str) -> Callable[..., Any]:
        """``fn``, with its exclusive time added to ``part``."""

        def timed(*args: Any, **kwargs: Any) -> Any:
            started = self.clock()
            self._inner.append(0.0)
            try:
                return fn(*args, **kwargs)
            finally:
                spent = self.clock() - started
                self.totals[part] = self.totals.get(part, 0.0) + spent - self._inner.pop()
                if self._inner:
                    self._inner[-1] += spent

        return timed

    def patch(self, owner: Any, name: str, part: str) -> None:
        """Replace ``owner.name`` (a method of an object, a function of a module) by its timed self."""
        setattr(owner, name, self.wrap(getattr(owner, name), part))
