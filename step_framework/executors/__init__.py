"""Where episodes run: in this process or in local worker processes.

Every executor takes the episodes still to run and yields their results as they finish (see
:class:`Executor`); the runner picks one from ``run.workers``.
"""

from __future__ import annotations

from .base import BuiltWorker, EpisodeWorker, Executor, StopRequested, WorkerFactory
from .local import LocalExecutor
from .processes import ProcessExecutor

__all__ = [
    "BuiltWorker", "EpisodeWorker", "Executor", "LocalExecutor", "ProcessExecutor", "StopRequested", "WorkerFactory",
]
