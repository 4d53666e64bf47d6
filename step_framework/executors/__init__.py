"""Where episodes run: in this process, in local worker processes, or as Ray tasks.

Every executor takes the episodes still to run and yields their results as they finish (see
:class:`Executor`); the runner picks one from ``run.backend`` and ``run.workers``.
"""

from __future__ import annotations

from .base import BuiltWorker, EpisodeWorker, Executor, StopRequested, WorkerFactory
from .local import LocalExecutor
from .processes import ProcessExecutor
from .ray_tasks import RayExecutor, ray_session, require_ray

__all__ = [
    "BuiltWorker", "EpisodeWorker", "Executor", "LocalExecutor", "ProcessExecutor", "RayExecutor", "StopRequested",
    "WorkerFactory", "ray_session", "require_ray",
]
