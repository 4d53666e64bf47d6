"""Local worker processes: a spawn process pool whose initializer builds the stages once per process."""

from __future__ import annotations

import multiprocessing
import multiprocessing.util
import signal
from collections.abc import Generator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..types import EpisodeResult, EpisodeSpec
from .base import StopRequested, WorkerFactory, build_or_report, lost_episodes, raise_build_error

#: This worker process's built worker (``"worker"``) or why it could not be built (``"error"``).
_state: dict[str, Any] = {}


def _init(factory: WorkerFactory, counter: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the main process handles Ctrl-C
    with counter.get_lock():
        counter.value += 1
        index = counter.value
    built = build_or_report(factory, index)
    if isinstance(built, dict):
        _state["error"] = built
        return
    # closes simulators and models when the pool shuts this process down
    multiprocessing.util.Finalize(None, built.close, exitpriority=10)
    _state["worker"] = built


def _run(episode: EpisodeSpec) -> dict[str, Any]:
    if "error" in _state:
        return {"worker_error": _state["error"]}
    return _state["worker"].run_episode(episode).to_dict()


def _succeeded(future: Future[Any]) -> bool:
    return future.done() and not future.cancelled() and future.exception() is None


class ProcessExecutor:
    """Runs episodes in ``workers`` spawned processes on this machine (``run.workers: N``).

    A process that dies ends the run with :class:`~step_framework.errors.RunAborted` naming the
    episodes not finished; finished ones have been yielded already."""

    def __init__(self, factory: WorkerFactory, workers: int) -> None:
        self.factory = factory
        self.workers = workers

    def map(self, episodes: Sequence[EpisodeSpec], stop: StopRequested) -> Generator[EpisodeResult, None, None]:
        if not episodes:
            return
        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(min(self.workers, len(episodes)), mp_context=ctx, initializer=_init,
                                   initargs=(self.factory, ctx.Value("i", 0)))
        futures = {pool.submit(_run, episode): episode for episode in episodes}
        cancelled = False
        try:
            for future in as_completed(futures):
                if stop() and not cancelled:
                    cancelled = True
                    for pending in futures:
                        pending.cancel()
                if future.cancelled():
                    continue
                try:
                    data = future.result()
                except BrokenProcessPool as exc:
                    lost = [e.episode_id for f, e in futures.items() if not _succeeded(f)]
                    raise lost_episodes("a worker process died", lost) from exc
                if "worker_error" in data:
                    raise_build_error(data["worker_error"])
                yield EpisodeResult.from_dict(data)
        finally:
            for pending in futures:
                pending.cancel()
            pool.shutdown(wait=True, cancel_futures=True)
