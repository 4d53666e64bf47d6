"""How many CPU threads one worker's native thread pools may use.

Software rendering, BLAS and torch each start one thread per core by default. One worker on
two cores gains from that; two workers on two cores each run two such pools and lose time to
oversubscription. The runner gives every factory a budget (:attr:`BuildContext.threads`) and
the plugins cap the pools they own with it.
"""

from __future__ import annotations

import os


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where the platform reports one)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def thread_budget(threads: int | None, workers: int) -> int:
    """``threads`` when the recipe sets it (``run.threads``), else this machine's cores shared among ``workers``."""
    if threads is not None:
        return threads
    return max(1, available_cores() // max(1, workers))
