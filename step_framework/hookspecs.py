"""Hook specifications of the STEP framework: only specs, one docstring each.

A plugin is a module (or object) with functions named like these specs and decorated with
:data:`step_framework.hookimpl`. Register it through the ``step_framework`` entry-point group
in your package's ``pyproject.toml``, or name its module in a recipe's ``plugins:`` list.

The life-cycle hooks are for observers (recorders, viewers, scorers): they see each episode's
whole :class:`~step_framework.types.EpisodeSpec` and raw observations, ground truth included.
A stage must not take its decisions from what an observer saw; ground truth reaches stages only
through registration as privileged.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pluggy

if TYPE_CHECKING:
    from .kinds import KindRegistry
    from .registry import StageRegistry
    from .run_info import RunInfo
    from .types import Action, EpisodeResult, EpisodeSpec, Observation, PlannerInput, PlannerReply

hookspec = pluggy.HookspecMarker("step_framework")


@hookspec
def step_register_kinds(kinds: KindRegistry) -> None:
    """Declare the stage kinds this plugin introduces, beyond the episode loop's eight.

    Call ``kinds.add(name, methods, summary=...)`` once per kind: ``methods`` names the methods
    every stage of the kind must have (a tuple of names, or a ``typing.Protocol`` class whose
    public methods they are), ``summary`` is one line for ``step-run plugins``. Any plugin may
    then register stages of the kind in ``step_register_stages``, and code that builds them
    finds them with ``registry.get(kind, name)``. The episode loop never builds them: the
    plugin that declares a kind owns when and how its stages run (``step-data`` builds the
    data plugin's ``teacher``, ``judge`` and ``skill`` stages). Every plugin's kinds are
    declared before any stage is registered, so the order plugins load in does not matter;
    a kind declared twice, or a stage of a kind no plugin declares, fails at start-up.

    Example (a learning plugin declaring trainers)::

        @hookimpl
        def step_register_kinds(kinds):
            kinds.add("trainer", ("train",), summary="fits a model to a dataset from a training recipe")

    :param kinds: the run's kinds, the loop's eight included.
    """


@hookspec
def step_register_stages(registry: StageRegistry) -> None:
    """Register the stages this plugin provides.

    Call ``registry.add(kind, name, factory, params=ParamsModel)`` once per stage. Keep this
    cheap: pass the factory as a ``"module:attribute"`` string so that heavy libraries
    (torch, transformers, sapien) are imported only when a recipe builds the stage. ``kind``
    is one of the episode loop's eight or a kind some plugin declares in
    ``step_register_kinds``.

    :param registry: the run's stage registry.
    """


@hookspec
def step_compute_metrics(results: list[EpisodeResult]) -> dict[str, Any]:
    """Compute summary metrics over finished episodes.

    Every implementation's dict is merged into ``metrics.json`` (and into each
    ``by_task_type`` entry, called once per task type); metrics are recomputed after every
    episode. Keys must not collide with another plugin's keys: a collision stops the run
    after its first episode with an error naming both plugins.

    :param results: the episodes to summarise, in split order (errored episodes included).
    :return: metric name → JSON-serialisable value.
    """


@hookspec
def step_run_start(run: RunInfo) -> None:
    """Called once per process, after the stages are built and before the first episode.

    The main process calls it with worker 0; with ``run.workers: N`` each worker process
    calls it again with its own index (1…N). On Ray (``run.backend: ray``) each Ray worker
    process calls it once per recipe it builds, with its process id as the index.

    :param run: the run's recipe, folder and worker index.
    """


@hookspec
def step_episode_start(run: RunInfo, episode: EpisodeSpec, observation: Observation) -> None:
    """Called after the environment is reset for ``episode``.

    :param run: the run's recipe, folder and worker index.
    :param episode: the episode that starts.
    :param observation: the first observation.
    """


@hookspec
def step_after_decision(
    run: RunInfo, episode: EpisodeSpec, planner_input: PlannerInput, reply: PlannerReply
) -> None:
    """Called after each planner call, before the decision is executed.

    :param run: the run's recipe, folder and worker index.
    :param episode: the running episode.
    :param planner_input: everything the planner saw.
    :param reply: what it chose (``reply.decision``), its reasoning and the call's cost.
    """


@hookspec
def step_after_action(
    run: RunInfo, episode: EpisodeSpec, action: Action, observation: Observation
) -> None:
    """Called after each low-level action the environment executed.

    :param run: the run's recipe, folder and worker index.
    :param episode: the running episode.
    :param action: the action sent.
    :param observation: the observation it produced (``last_action_success`` tells the outcome).
    """


@hookspec
def step_episode_end(run: RunInfo, episode: EpisodeSpec, result: EpisodeResult) -> None:
    """Called when an episode ends, errors included, before its result is written.

    Implementations may add JSON-serialisable entries to ``result.extra``.

    :param run: the run's recipe, folder and worker index.
    :param episode: the episode that ended.
    :param result: its result.
    """


@hookspec
def step_run_end(run: RunInfo, metrics: dict[str, Any]) -> None:
    """Called once in the main process after ``metrics.json`` is written.

    :param run: the run's recipe, folder and worker index (0).
    :param metrics: the run's summary metrics.
    """
