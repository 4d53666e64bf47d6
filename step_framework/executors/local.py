"""The in-process executor: one episode after another, with the stages built in this process."""

from __future__ import annotations

from collections.abc import Generator, Sequence

from ..types import EpisodeResult, EpisodeSpec
from .base import EpisodeWorker, StopRequested


class LocalExecutor:
    """Runs episodes in this process with a worker built here (``run.workers: 1``)."""

    def __init__(self, worker: EpisodeWorker) -> None:
        self.worker = worker

    def map(self, episodes: Sequence[EpisodeSpec], stop: StopRequested) -> Generator[EpisodeResult, None, None]:
        for episode in episodes:
            if stop():
                return
            yield self.worker.run_episode(episode)
