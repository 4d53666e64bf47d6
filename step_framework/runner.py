"""Running a recipe: build the stages, run the split's episodes, write the run folder.

Episodes run in this process (``run.workers: 1``), in N spawned worker processes, or as Ray
tasks (``run.backend: ray``); the worker processes build their own stages (see
:mod:`step_framework.executors`). Results are appended as episodes finish, one record per
episode id, and a resumed run skips the ids it holds; metrics are computed over the results in
split order, so they depend neither on the number of workers nor on the backend.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, closing, contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .disk import DiskFull
from .errors import UserError, show_stage_api_deprecations
from .executors import EpisodeWorker, Executor, LocalExecutor, ProcessExecutor, RayExecutor, ray_session
from .folder_lock import FolderLock
from .loop import EpisodeRunner, Limits, Stages
from .metrics import compute_metrics
from .plugins import Plugins, load_plugins
from .recipe import LoadedRecipe, Recipe, load_recipe, validate_stages, with_plugins
from .registry import PublicCatalogue
from .run_folder import LOG_FILE, RunFolder, RunLog, provenance
from .progress import Progress
from .run_info import RunInfo
from .seeding import seed_everything
from .stages import STAGE_KINDS, STAGE_PROTOCOLS, BuildContext, environment_settings, protocol_methods
from .threads import thread_budget
from .types import EpisodeResult, EpisodeSpec, public_seed

log = logging.getLogger("step_framework.run")


#: What a run does with each episode: ``job(stages, hook, run, limits)`` gives the worker that
#: runs them. ``step-run`` uses :class:`EpisodeRunner`; ``step-data`` passes its collector.
#: Workers are spawned processes or Ray workers, so a job must be importable (a module-level class or function).
EpisodeJob = Callable[[Stages, Any, RunInfo, Limits], EpisodeWorker]


def prepare(
    recipe_path: str | Path,
    overrides: Sequence[str] = (),
    extra_plugins: Sequence[str] = (),
    model: type[Recipe] = Recipe,
) -> tuple[Plugins, LoadedRecipe]:
    """Load a recipe (of schema ``model``) and its plugins and validate every stage; raises
    UserError on mistakes."""
    loaded = with_plugins(load_recipe(recipe_path, overrides, model), extra_plugins)
    plugins = load_plugins(loaded.plugin_modules)
    return plugins, validate_stages(loaded, plugins.stages)


def build_stages(recipe: Recipe, plugins: Plugins) -> Stages:
    """Build the recipe's stages in order; each factory sees the stages built before it."""
    privileged = frozenset(
        kind for kind in STAGE_KINDS if (config := recipe.stage(kind)) and plugins.stages.get(kind, config.type).privileged
    )
    names = {kind: config.type if (config := recipe.stage(kind)) else None for kind in STAGE_KINDS}
    return Stages(**_build(recipe, plugins, STAGE_KINDS), privileged=privileged, names=names)


def build_environment(recipe: Recipe, plugins: Plugins) -> Any:
    """Build the recipe's environment alone (to list its episodes)."""
    return _build(recipe, plugins, ["environment"])["environment"]


def _build(recipe: Recipe, plugins: Plugins, kinds: Sequence[str]) -> dict[str, Any]:
    configs = {kind: recipe.stage(kind) for kind in STAGE_KINDS}
    specs = {kind: plugins.stages.get(kind, config.type) for kind, config in configs.items() if config is not None}
    params = {kind: spec.params.model_validate(configs[kind].params) for kind, spec in specs.items()}
    context = BuildContext(
        seed=recipe.seed,
        recipe_name=recipe.name,
        registry=plugins.stages,
        stage_types={kind: config.type if config else None for kind, config in configs.items()},
        stage_params=params,
        threads=thread_budget(recipe.run.threads, recipe.run.workers),
    )
    public = PublicCatalogue(plugins.stages)
    for kind in STAGE_KINDS:
        if kind not in specs or kind not in kinds:
            continue
        spec = specs[kind]
        # the environment holds the ground truth (and its params rebuild the split): only privileged
        # factories get the built stages, the whole registry, every stage's params and held-out wording
        readable = {k: p for k, p in params.items() if k == kind or (k in spec.reads and k != "environment")}
        seen = context if spec.privileged else dataclasses.replace(
            context, stages={}, registry=public, stage_params=readable,
            environment_settings=dict(context.environment_settings))
        if not spec.privileged and context.environment_vocabulary is not None:
            seen = dataclasses.replace(seen, environment_vocabulary=context.environment_vocabulary.public())
        stage = spec.build(params[kind], seen)
        missing = [m for m in protocol_methods(kind) if not callable(getattr(stage, m, None))]
        if missing:
            raise UserError(
                f"{kind} '{spec.name}' (plugin {spec.plugin}) built a {type(stage).__name__} "
                f"without the method(s) {', '.join(missing)} of the {kind} protocol",
                hint=f"give {type(stage).__name__} the method(s) {', '.join(missing)} (see "
                f"{STAGE_PROTOCOLS[kind].__name__} in step_framework/stages.py), or choose another {kind} type "
                "in the recipe",
            )
        context.stages[kind] = stage
        if kind == "environment":
            context.environment_vocabulary = stage.vocabulary()
            context.environment_settings = environment_settings(stage)
    return context.stages


def close_stages(stages: Stages) -> None:
    for stage in reversed(stages.all()):
        close = getattr(stage, "close", None)
        if callable(close):
            close()


def _limits(recipe: Recipe) -> Limits:
    run = recipe.run
    return Limits(run.max_steps, run.max_failed_actions, run.max_local_steps)


def _episode_seed(recipe: Recipe, episode: EpisodeSpec) -> int:
    """The global generators' seed of an episode: from the recipe's seed and the episode's public
    seed (never the environment's, which may lead to the scene)."""
    return (recipe.seed * 1_000_003 + public_seed(episode.episode_id)) % 2**31


# --------------------------------------------------------------------------- workers


class SeededWorker:
    """A job's worker that seeds the global generators from the recipe and the episode before
    each episode, and closes the stages it was given (a :class:`~step_framework.executors.BuiltWorker`)."""

    def __init__(self, recipe: Recipe, worker: EpisodeWorker, stages: Stages | None = None) -> None:
        self.recipe = recipe
        self.worker = worker
        self.stages = stages

    def run_episode(self, episode: EpisodeSpec) -> EpisodeResult:
        seed_everything(_episode_seed(self.recipe, episode))
        return self.worker.run_episode(episode)

    def close(self) -> None:
        if self.stages is not None:
            close_stages(self.stages)


@dataclass(frozen=True)
class StageWorkerFactory:
    """Builds a recipe's stages and episode job in a worker process (a
    :class:`~step_framework.executors.WorkerFactory`: plain data, so it pickles)."""

    recipe_data: dict[str, Any]
    recipe_model: type[Recipe]
    job: EpisodeJob
    plugin_modules: tuple[str, ...]
    run_dir: str

    def key(self) -> str:
        named = [self.recipe_data, _qualname(self.recipe_model), _qualname(self.job), self.plugin_modules, self.run_dir]
        return hashlib.sha256(json.dumps(named, sort_keys=True).encode()).hexdigest()

    def build(self, index: int) -> SeededWorker:
        show_stage_api_deprecations()  # as the command that started this worker process does
        recipe = self.recipe_model.model_validate(self.recipe_data)
        plugins = load_plugins(list(self.plugin_modules))
        stages = build_stages(recipe, plugins)
        try:
            run = RunInfo(recipe, Path(self.run_dir), worker=index)
            plugins.hook.step_run_start(run=run)
            return SeededWorker(recipe, self.job(stages, plugins.hook, run, _limits(recipe)), stages)
        except BaseException:
            close_stages(stages)
            raise


def _qualname(obj: Any) -> str:
    return f"{obj.__module__}.{getattr(obj, '__qualname__', type(obj).__qualname__)}"


def _executor(
    loaded: LoadedRecipe, plugins: Plugins, job: EpisodeJob, stages: Stages | None, run: RunInfo
) -> Executor:
    """The executor ``run.backend`` and ``run.workers`` ask for (``stages``: built here, for one process)."""
    recipe = loaded.recipe
    if stages is not None:
        return LocalExecutor(SeededWorker(recipe, job(stages, plugins.hook, run, _limits(recipe))))
    modules = tuple(info.module for info in plugins.infos if info.distribution == "" and info.module)
    factory = StageWorkerFactory(loaded.to_dict(), type(recipe), job, modules, str(run.run_dir))
    if recipe.run.backend == "ray":
        return RayExecutor(factory, recipe.run.workers, recipe.run.address)
    return ProcessExecutor(factory, recipe.run.workers)


def executor_session(recipes: Sequence[Recipe]) -> AbstractContextManager[None]:
    """Keep one Ray session open across several runs (a sweep's cells), so Ray's worker
    processes, and the stages they built, outlive each run; nothing to do without Ray."""
    on_ray = [r for r in recipes if r.run.backend == "ray"]
    if not on_ray:
        return nullcontext()
    return ray_session(on_ray[0].run.address, max(r.run.workers for r in on_ray))


class StopRequest:
    """Set by the first Ctrl-C: the runner finishes the running episode(s), then stops."""

    def __init__(self) -> None:
        self.requested = False


@contextmanager
def graceful_interrupt(stream: Any = None) -> Iterator[StopRequest]:
    """First Ctrl-C asks to stop after the running episode; a second one stops at once.

    Stopping between episodes keeps simulators and models from being torn down half-way
    (a SAPIEN scene collected in the middle of a reset can crash the process).
    """
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, frame: Any) -> None:
        if stop.requested:
            raise KeyboardInterrupt
        stop.requested = True
        (stream or sys.stderr).write("\nstopping after the running episode; press Ctrl-C again to stop now\n")

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


# --------------------------------------------------------------------------- the run


@dataclass
class RunOutcome:
    """What a run produced."""

    run_dir: Path
    metrics: dict[str, Any]
    results: list[EpisodeResult] = field(default_factory=list)
    interrupted: bool = False
    failed_fast: EpisodeResult | None = None


def _select(episodes: list[EpisodeSpec], recipe: Recipe) -> list[EpisodeSpec]:
    ids = [e.episode_id for e in episodes]
    if len(set(ids)) != len(ids):
        raise RuntimeError("the environment's split has duplicate episode ids")
    return episodes[: recipe.run.episodes] if recipe.run.episodes else episodes


def _attach_log(run_dir: Path) -> logging.Handler:
    handler = RunLog(run_dir / LOG_FILE, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    return handler


def run_recipe(
    plugins: Plugins,
    loaded: LoadedRecipe,
    *,
    job: EpisodeJob = EpisodeRunner,
    resume: bool = False,
    overwrite: bool = False,
    fail_fast: bool = False,
    show_progress: bool = True,
    argv: Sequence[str] = (),
) -> RunOutcome:
    """Run a validated recipe to the end, to the first Ctrl-C, or to the first error with fail_fast.

    ``job`` says what is done with each episode (see :data:`EpisodeJob`). The run folder is locked
    first: a second writer stops before anything is built (:class:`~step_framework.folder_lock.FolderBusy`)."""
    recipe = loaded.recipe
    # the folder locked first, then Ray joined (or started), before anything is built or written
    with FolderLock(recipe.out_dir, command=argv[0] if argv else ""), executor_session([recipe]):
        in_process = recipe.run.backend == "local" and recipe.run.workers == 1
        # Build before touching the run folder: a stage that cannot be built leaves nothing behind.
        stages = build_stages(recipe, plugins) if in_process else None
        try:
            if stages is not None:
                episodes = _select(stages.environment.episodes(), recipe)
            else:
                environment = build_environment(recipe, plugins)
                try:
                    episodes = _select(environment.episodes(), recipe)
                finally:
                    environment.close()
            folder = RunFolder(recipe.out_dir)
            distributions = [info.distribution for info in plugins.infos]
            folder.prepare(loaded.to_dict(), provenance(distributions, list(argv)), resume=resume, overwrite=overwrite)
            handler = _attach_log(folder.path)
            try:
                return _run_episodes(plugins, loaded, job, stages, folder, episodes, fail_fast, show_progress)
            finally:
                log.removeHandler(handler)
                handler.close()
        finally:
            if stages is not None:
                close_stages(stages)


def _run_episodes(
    plugins: Plugins,
    loaded: LoadedRecipe,
    job: EpisodeJob,
    stages: Stages | None,
    folder: RunFolder,
    episodes: list[EpisodeSpec],
    fail_fast: bool,
    show_progress: bool,
) -> RunOutcome:
    recipe = loaded.recipe
    run = RunInfo(recipe, folder.path, worker=0)
    order = {e.episode_id: i for i, e in enumerate(episodes)}
    finished = {k: v for k, v in folder.finished().items() if k in order}
    todo = [e for e in episodes if e.episode_id not in finished]
    log.info("run %s: %d episodes, %d already done, workers=%d, backend=%s", recipe.name, len(episodes), len(finished),
             recipe.run.workers, recipe.run.backend)
    progress = Progress(len(episodes), list(finished.values()), enabled=show_progress)
    outcome = RunOutcome(folder.path, {})
    full: DiskFull | None = None
    plugins.hook.step_run_start(run=run)
    try:
        with graceful_interrupt() as stop:
            executor = _executor(loaded, plugins, job, stages, run)
            with closing(executor.map(todo, lambda: stop.requested)) as results:
                for result in results:
                    folder.append(result)
                    finished[result.episode_id] = result
                    progress.update(result)
                    log.info("episode %s: %s", result.episode_id, _summary(result))
                    if result.error:
                        log.error("episode %s raised:\n%s", result.episode_id, result.error)
                        if fail_fast:
                            outcome.failed_fast = result
                            break
                    folder.write_metrics(_final_metrics(plugins, recipe, finished, order, complete=False))
            outcome.interrupted = stop.requested and len(finished) < len(episodes)
    except KeyboardInterrupt:
        outcome.interrupted = True
    except DiskFull as exc:  # a clear stop: what was written stays, --resume finishes the run
        full = exc
    finally:
        progress.close()
        if outcome.interrupted:
            log.warning("interrupted after %d/%d episodes", len(finished), len(episodes))
        outcome.results = sorted(finished.values(), key=lambda r: order[r.episode_id])
        outcome.metrics = _final_metrics(plugins, recipe, finished, order, complete=len(finished) == len(episodes))
        try:
            folder.write_metrics(outcome.metrics)
        except DiskFull as exc:
            full = full or exc
    if full is not None:
        raise folder.full_disk(full, set(finished), len(episodes))
    plugins.hook.step_run_end(run=run, metrics=outcome.metrics)
    return outcome


def _final_metrics(
    plugins: Plugins, recipe: Recipe, finished: dict[str, EpisodeResult], order: dict[str, int], complete: bool
) -> dict[str, Any]:
    ordered = sorted(finished.values(), key=lambda r: order[r.episode_id])
    metrics = compute_metrics(plugins, ordered)
    metrics["complete"] = complete
    metrics["episodes_in_split"] = len(order)
    metrics["oracle"] = list(recipe.oracle)  # the ground truth these numbers were made with
    return metrics


def _summary(result: EpisodeResult) -> str:
    outcome = "error" if result.error else ("success" if result.success else "fail")
    return (
        f"{outcome} stop={result.stop_reason} steps={result.steps} calls={result.planner_calls} "
        f"gc={result.conditions_met}/{result.conditions_total} time={result.duration_s:.2f}s"
    )


def run_file(
    recipe_path: str | Path, overrides: Sequence[str] = (), **kwargs: Any
) -> RunOutcome:
    """Convenience for scripts and tests: :func:`prepare` then :func:`run_recipe`."""
    plugins, loaded = prepare(recipe_path, overrides)
    return run_recipe(plugins, loaded, **kwargs)
