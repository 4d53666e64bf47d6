"""Ray: each episode is a task, retried when the process running it dies.

Ray's worker processes outlive their tasks, so each keeps the worker it built (stages,
simulator, render context) in a module global keyed by :meth:`WorkerFactory.key`; the next
task of the same recipe on that process reuses it. Tasks rather than actors: a task whose
process dies is rescheduled on another (``max_retries``), while ``ActorPool`` keeps handing work
to a dead actor. Ray is optional (``pip install -e .[ray]``) and imported only here, on use.
"""

from __future__ import annotations

import atexit
import logging
import os
import socket
from collections import deque
from collections.abc import Generator, Iterator, Sequence
from contextlib import contextmanager
from types import ModuleType
from typing import Any

from ..errors import UserError
from ..types import EpisodeResult, EpisodeSpec
from .base import BuiltWorker, StopRequested, WorkerFactory, build_or_report, lost_episodes, raise_build_error

#: Times Ray runs an episode again after the process running it died.
MAX_RETRIES = 3
#: How long the main process waits for a result before it looks at a stop request again (s).
POLL_S = 0.5

#: In each Ray worker process: the worker it built last (``"worker"``) and its factory key (``"key"``).
_cached: dict[str, Any] = {}


def require_ray() -> ModuleType:
    """The ``ray`` module, or a :class:`UserError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise UserError(
            "run.backend: ray (--backend ray) needs the ray package, which is not installed",
            hint="pip install -e .[ray], or run on local processes (run.backend: local, the default)",
        ) from None
    return ray


@contextmanager
def ray_session(address: str | None, num_cpus: int) -> Iterator[None]:
    """Ray, connected for the duration: join the cluster at ``address``, or start a local
    instance with ``num_cpus`` CPUs. A session that is already open (a sweep's, a test's, the
    caller's) is used as it is and left open."""
    ray = require_ray()
    if ray.is_initialized():
        yield
        return
    if address:
        _check_reachable(address)
    where = {"address": address} if address else {"num_cpus": num_cpus, "include_dashboard": False}
    try:
        ray.init(**where, logging_level=logging.WARNING)
    except ConnectionError as exc:
        raise _unreachable(address, str(exc)) from None
    try:
        yield
    finally:
        ray.shutdown()


def _unreachable(address: str | None, why: str) -> UserError:
    return UserError(
        f"cannot join the Ray cluster at {address!r}: {why}",
        hint="start it with `ray start --head`, fix --address / run.address, or leave it unset for a local instance",
    )


def _check_reachable(address: str) -> None:
    """Fail at once on a ``HOST:PORT`` nothing listens on (``ray.init`` would retry for minutes)."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return  # "auto" and the like: Ray resolves them
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise _unreachable(address, f"nothing answers on {host}:{port} ({exc.strerror or exc})") from None


def _close_cached() -> None:
    worker = _cached.pop("worker", None)
    if worker is not None:
        worker.close()


def _worker_for(factory: WorkerFactory) -> BuiltWorker | dict[str, Any]:
    """This process's worker for ``factory``: the cached one, or a new one built now."""
    key = factory.key()
    if _cached.get("key") == key:
        return _cached["worker"]
    built = build_or_report(factory, os.getpid())
    if isinstance(built, dict):
        return built
    previous = _cached.get("worker")
    if previous is None:
        atexit.register(_close_cached)
    _cached.update(key=key, worker=built)
    if previous is not None:
        previous.close()  # after the new one is built, so SAPIEN's render context stays alive
    return built


def _run_task(factory: WorkerFactory, episode: EpisodeSpec) -> dict[str, Any]:
    """The Ray task: one episode, on this process's worker."""
    worker = _worker_for(factory)
    if isinstance(worker, dict):
        return {"worker_error": worker}
    return worker.run_episode(episode).to_dict()


class RayExecutor:
    """Runs episodes as Ray tasks, at most ``workers`` at a time (``run.backend: ray``).

    ``address`` joins a running cluster; without it a local instance with ``workers`` CPUs is
    started for the run (or an open session is used). An episode whose process dies more than
    ``max_retries`` times is reported, once the others are done, as a
    :class:`~step_framework.errors.RunAborted` naming it."""

    def __init__(self, factory: WorkerFactory, workers: int, address: str | None = None,
                 max_retries: int = MAX_RETRIES) -> None:
        self.factory = factory
        self.workers = workers
        self.address = address
        self.max_retries = max_retries

    def map(self, episodes: Sequence[EpisodeSpec], stop: StopRequested) -> Generator[EpisodeResult, None, None]:
        if not episodes:
            return
        ray = require_ray()
        with ray_session(self.address, self.workers):
            task = ray.remote(num_cpus=1, max_retries=self.max_retries)(_run_task)
            factory = ray.put(self.factory)
            waiting = deque(episodes)
            running: dict[Any, EpisodeSpec] = {}
            lost: list[str] = []
            try:
                while True:
                    # a bounded window: a stop request only has to wait for the tasks running now
                    while waiting and len(running) < self.workers and not stop():
                        episode = waiting.popleft()
                        running[task.remote(factory, episode)] = episode
                    if not running:
                        break
                    done, _ = ray.wait(list(running), num_returns=1, timeout=POLL_S)
                    for ref in done:
                        episode = running.pop(ref)
                        try:
                            data = ray.get(ref)
                        except ray.exceptions.RayTaskError as exc:  # the job raised: as with local processes, the run stops
                            if isinstance(exc.cause, UserError):  # a full disk, a stage's wrong type: its one message
                                raise exc.cause from None
                            raise
                        except ray.exceptions.RayError:  # its process died on every try
                            lost.append(episode.episode_id)
                            continue
                        if "worker_error" in data:
                            raise_build_error(data["worker_error"])
                        yield EpisodeResult.from_dict(data)
            finally:
                for ref in running:
                    ray.cancel(ref)
            if lost:
                raise lost_episodes(f"Ray worker processes died {self.max_retries + 1} times", lost)
