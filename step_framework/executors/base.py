"""What every executor shares: the worker it drives, how a worker is built elsewhere, and how a
worker that failed to build is reported back.

An executor takes the episodes still to run and yields each one's result as it finishes, in
any order; the runner writes one record per episode id, so which executor ran an episode, and
how often it was tried, never shows in the run folder.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Generator, Iterable, Sequence
from typing import Any, Protocol

from ..errors import RunAborted, UserError
from ..types import EpisodeResult, EpisodeSpec

#: Asked between episodes; true once the user asked the run to stop (the first Ctrl-C).
StopRequested = Callable[[], bool]


class EpisodeWorker(Protocol):
    """Runs one episode with built stages and reports its result (:class:`~step_framework.loop.EpisodeRunner` does)."""

    def run_episode(self, episode: EpisodeSpec) -> EpisodeResult: ...


class BuiltWorker(EpisodeWorker, Protocol):
    """A worker an executor built in its own process, and closes when that process is done with it."""

    def close(self) -> None: ...


class WorkerFactory(Protocol):
    """Builds a worker inside the process that will run episodes; must pickle (it travels there)."""

    def key(self) -> str:
        """Names what :meth:`build` builds: equal keys build interchangeable workers."""
        ...

    def build(self, index: int) -> BuiltWorker:
        """Build the stages and the worker; ``index`` tells this process apart from the others."""
        ...


class Executor(Protocol):
    """Runs episodes somewhere and yields their results as they finish."""

    def map(self, episodes: Sequence[EpisodeSpec], stop: StopRequested) -> Generator[EpisodeResult, None, None]:
        """Yield one result per episode, in the order they finish. Once ``stop()`` is true no new
        episode starts; those already running finish and are yielded. Closing the generator
        early gives back what it holds (processes, tasks, a Ray session it opened)."""
        ...


def build_or_report(factory: WorkerFactory, index: int) -> BuiltWorker | dict[str, Any]:
    """``factory.build(index)``, or, if it raises, a picklable report of why (for :func:`raise_build_error`)."""
    try:
        return factory.build(index)
    except BaseException as exc:  # reported back through the episode this worker was given
        if isinstance(exc, UserError):
            return {"user_error": exc.message, "hint": exc.hint}
        return {"traceback": traceback.format_exc()}


def raise_build_error(error: dict[str, Any]) -> None:
    """Raise, in the main process, what :func:`build_or_report` reported from a worker process."""
    if "user_error" in error:
        raise UserError(error["user_error"], hint=error["hint"])
    raise RunAborted("a worker process failed to build its stages:\n" + error["traceback"])


def lost_episodes(cause: str, episode_ids: Iterable[str]) -> RunAborted:
    """The error that ends a run whose episodes ``episode_ids`` cannot finish because of ``cause``."""
    lost = sorted(episode_ids)
    return RunAborted(f"{cause} while running episode(s) {', '.join(lost[:8])}{' …' if len(lost) > 8 else ''}; "
                      "finished episodes are kept, continue with --resume")
