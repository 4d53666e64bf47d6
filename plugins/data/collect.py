"""Runs the expert through one episode with the recipe's perception stack and makes its samples.

:class:`DataCollector` is the ``step-data`` episode job (see
:data:`step_framework.runner.EpisodeJob`): the runner gives it the built stages in each worker
and calls :meth:`DataCollector.run_episode` per episode. The episode runs through the episode
loop (:class:`~step_framework.loop.EpisodeRunner`), as in ``step-run``, with the expert as the
planner; a :class:`~.observe.KeyframeObserver` keeps a keyframe per decision, with the planner
input a planner would receive there. Once the trajectory is known each keyframe is labelled
(eq. 9), given the history of a planner that followed the labels, and turned into samples by
:mod:`.samples`. The episode's samples are written in one atomic step before its result is
returned, so a killed run never keeps half an episode and a resumed one never writes an episode
twice.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from typing import Any

from step_framework.disk import DiskFull
from step_framework.errors import UserError
from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.plugins import load_plugins
from step_framework.run_info import RunInfo
from step_framework.stages import BuildContext
from step_framework.types import EpisodeResult, EpisodeSpec

from .observe import KeyframeObserver
from .params import ComponentConfig, DataRecipe
from .samples import SampleMaker, write_episode


def build_component(registry: Any, kind: str, config: ComponentConfig, context: BuildContext) -> Any:
    spec = registry.get(kind, config.type, where=f"data.{kind}: ")
    return spec.build(spec.params.model_validate(config.params), context)


class DataCollector:
    """The ``step-data`` episode job: one expert episode in, its samples written, a result out."""

    def __init__(self, stages: Stages, hook: Any, run: RunInfo, limits: Limits) -> None:
        recipe = run.recipe
        if not isinstance(recipe, DataRecipe):
            raise TypeError("DataCollector runs step-data recipes")
        self.stages = stages
        self.hook = hook
        self.run = run
        self.limits = limits
        self.config = recipe.data
        self.vocabulary = stages.environment.vocabulary().public()  # samples train models: no held-out wording
        if not callable(getattr(stages.environment, "scene_objects", None)):
            raise UserError(
                f"environment '{recipe.environment.type}' offers no scene_objects(): the data engine needs the "
                "scene's ground truth to write and check samples",
                hint="use an environment that implements scene_objects() (the sapien environment does)",
            )
        plugins = load_plugins(recipe.plugins)
        context = BuildContext(seed=recipe.seed, recipe_name=recipe.name, registry=plugins.stages,
                               environment_vocabulary=self.vocabulary)
        self.teacher = build_component(plugins.stages, "teacher", self.config.teacher, context)
        judge = self.config.judge
        self.judge = build_component(plugins.stages, "judge", judge, context) if judge else None
        self.skills = [(c.type, build_component(plugins.stages, "skill", c, context)) for c in self.config.skills]
        needs = set().union(*(getattr(s, "needs", frozenset()) for _, s in self.skills))
        self.north_renderer = self._north_renderer(plugins, recipe) if "north_map" in needs else None
        self.maker = SampleMaker(self.config, self.vocabulary, run.run_dir)
        # the expert reads no prompt, so the loop renders no map for it: each keyframe renders the
        # map for its own ground-truth subgoal (see KeyframeObserver), which the loop cannot know
        self.loop_stages = dataclasses.replace(stages, map_renderer=None)

    @staticmethod
    def _north_renderer(plugins: Any, recipe: DataRecipe) -> Any:
        config = recipe.map_renderer
        if config is None:
            raise UserError("a skill asks for the north-up map but the recipe has no map_renderer",
                            hint="name a map_renderer (asm), or drop the pose skill from data.skills")
        spec = plugins.stages.get("map_renderer", config.type)
        if "heading_normalization" not in spec.params.model_fields:
            raise UserError(
                f"map_renderer '{config.type}' has no heading_normalization parameter to draw the north-up map "
                "the pose skill shows", hint="use the asm renderer, or drop the pose skill from data.skills")
        params = spec.params.model_validate({**config.params, "heading_normalization": False})
        return spec.build(params, BuildContext(seed=recipe.seed, recipe_name=recipe.name))

    # -- one episode -------------------------------------------------------------------

    def run_episode(self, episode: EpisodeSpec) -> EpisodeResult:
        """Drive ``episode`` through the episode loop, keeping its keyframes, then write its samples."""
        started = time.perf_counter()
        observer = KeyframeObserver(self.stages, self.config, self.vocabulary, self.north_renderer)
        result = EpisodeRunner(self.loop_stages, self.hook, self.run, self.limits, observer).run_episode(episode)
        if result.error is None:
            try:
                kept = result.success or self.config.keep_failed_episodes
                keyframes = observer.keyframes() if kept else []
                result.extra["data"] = write_episode(self.maker, episode, keyframes, self.teacher, self.judge,
                                                     self.skills)
            except DiskFull:  # every episode would fail the same way: the run stops
                raise
            except Exception:  # one broken episode is recorded, the run goes on
                result.stop_reason = "error"
                result.error = traceback.format_exc()
                result.success = False
        result.duration_s = round(time.perf_counter() - started, 3)
        return result
