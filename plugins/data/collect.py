"""Runs one episode with the recipe's perception stack and makes its samples.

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

In an on-policy round (``data.onpolicy``) the recipe's planner (the learner) sits behind an
:class:`~.driver.OnPolicyDriver`: it or the teacher acts, and every decision's state is a
keyframe labelled where it was visited (:mod:`.labeller`); its history and last outcome are the
loop's, so a failed decision's successor is a failure keyframe.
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
from step_framework.registry import PublicCatalogue
from step_framework.run_info import RunInfo
from step_framework.stages import BuildContext, environment_settings
from step_framework.threads import thread_budget
from step_framework.types import EpisodeResult, EpisodeSpec, Observation, PlannerInput

from .driver import Mixing, OnPolicyDriver, labelled_keyframes
from .keyframe import Keyframe
from .labeller import Labeller
from .observe import KeyframeObserver, make_keyframe
from .params import ComponentConfig, DataRecipe
from .samples import SampleMaker, write_episode


def build_component(registry: Any, kind: str, config: ComponentConfig, context: BuildContext) -> Any:
    spec = registry.get(kind, config.type, where=f"data.{kind}: ")
    return spec.build(spec.params.model_validate(config.params), context)


class DataCollector:
    """The ``step-data`` episode job: one episode in, its samples written, a result out."""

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
        self.onpolicy = self.config.onpolicy
        if self.onpolicy is None:
            # the expert reads no prompt, so the loop renders no map for it: each keyframe renders the
            # map for its own ground-truth subgoal (see KeyframeObserver), which the loop cannot know
            self.loop_stages = dataclasses.replace(stages, map_renderer=None)
        else:  # the learner reads the map the loop renders for the decomposer's subgoals
            self.loop_stages = stages
            if not callable(getattr(stages.environment, "expert_advice", None)):
                raise UserError(
                    f"environment '{recipe.environment.type}' offers no expert_advice(): an on-policy round needs "
                    "the expert's next step from any state to label the states the learner visits",
                    hint="use the sapien environment, or drop data.onpolicy",
                )
            explorer = self._explorer(plugins, recipe, stages)
            self.labeller = Labeller(stages.environment, explorer, self.config)
            share = self.onpolicy.expert_share
            self.mixing_seed = f"{recipe.seed}:round-{self.onpolicy.round}"
            self.driver = OnPolicyDriver(stages.planner, self.labeller,
                                         Mixing(share, self.onpolicy.mix, self.mixing_seed), self._visited_keyframe)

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

    @staticmethod
    def _explorer(plugins: Any, recipe: DataRecipe, stages: Stages) -> Any:
        """The search teacher, built as the runner builds a planner that is not privileged: no
        stages, no environment in its registry, the environment's public vocabulary."""
        assert recipe.data.onpolicy is not None
        config = recipe.data.onpolicy.explorer
        spec = plugins.stages.get("planner", config.type, where="data.onpolicy.explorer.type: ")
        params = spec.params.model_validate(config.params)
        environment = stages.environment
        context = BuildContext(
            seed=recipe.seed, recipe_name=recipe.name, registry=PublicCatalogue(plugins.stages),
            stage_types={"planner": config.type}, stage_params={"planner": params},
            environment_vocabulary=environment.vocabulary().public(),
            environment_settings=environment_settings(environment),
            threads=thread_budget(recipe.run.threads, recipe.run.workers),
        )
        return spec.build(params, context)

    def _visited_keyframe(self, seen: PlannerInput, episode: EpisodeSpec, observation: Observation) -> Keyframe:
        """The keyframe of a state an on-policy episode visits, as the loop presented it."""
        assert self.onpolicy is not None
        keyframe = make_keyframe(self.stages, episode, seen, seen.subgoal_index, self.vocabulary, self.north_renderer,
                                 observation=observation, rendered=seen.rendered_map, as_visited=True)
        keyframe.trajectory = f"{episode.episode_id}@r{self.onpolicy.round}"
        return keyframe

    # -- one episode -------------------------------------------------------------------

    def run_episode(self, episode: EpisodeSpec) -> EpisodeResult:
        """Drive ``episode`` through the episode loop, keeping its keyframes, then write its samples."""
        started = time.perf_counter()
        if self.onpolicy is None:
            observer = KeyframeObserver(self.stages, self.config, self.vocabulary, self.north_renderer)
            result = EpisodeRunner(self.loop_stages, self.hook, self.run, self.limits, observer).run_episode(episode)
        else:
            stages = dataclasses.replace(self.loop_stages, planner=self.driver)
            result = EpisodeRunner(stages, self.hook, self.run, self.limits, self.driver.observer).run_episode(episode)
        if result.error is None:
            try:
                counts = None
                if self.onpolicy is None:
                    kept = result.success or self.config.keep_failed_episodes
                    keyframes = observer.keyframes() if kept else []
                else:  # every visited state is labelled where it is: failed episodes teach as much
                    keyframes, counts = labelled_keyframes(self.driver.visits, self.onpolicy.round)
                result.extra["data"] = write_episode(self.maker, episode, keyframes, self.teacher, self.judge,
                                                     self.skills)
                if counts is not None:
                    result.extra["data"]["onpolicy"] = counts
            except DiskFull:  # every episode would fail the same way: the run stops
                raise
            except Exception:  # one broken episode is recorded, the run goes on
                result.stop_reason = "error"
                result.error = traceback.format_exc()
                result.success = False
        result.duration_s = round(time.perf_counter() - started, 3)
        return result
