"""Runs the expert through one episode with the recipe's perception stack and makes its samples.

:class:`DataCollector` is the ``step-data`` episode job (see
:data:`step_framework.runner.EpisodeJob`): the runner gives it the built stages in each worker
and calls :meth:`DataCollector.run_episode` per episode, exactly as it calls the episode loop
for ``step-run``. Per expert step the view is segmented, the map updated and the markers drawn,
as the loop does; keyframes keep the planner input a planner would receive there. Once the
trajectory is known each keyframe is labelled (eq. 9), given the history of a planner that
followed the labels, and turned into samples by :mod:`.samples`. The episode's samples are
written in one atomic step before its result is returned, so a killed run never keeps half an
episode and a resumed one never writes an episode twice.
"""

from __future__ import annotations

import dataclasses
import time
import traceback
from collections import Counter
from typing import Any

import numpy as np

from step_framework.errors import UserError
from step_framework.loop import Limits, Stages, perceive
from step_framework.plugins import load_plugins
from step_framework.run_info import RunInfo
from step_framework.stages import BuildContext
from step_framework.types import (
    Action,
    Decision,
    EpisodeResult,
    EpisodeSpec,
    Observation,
    PlannerInput,
    Pose2D,
    Segmentation,
    SemanticMap,
)

from .keyframe import Keyframe, Truth
from .labels import ExpertStep, SubgoalTracker, decision_chain, marker_label
from .params import ComponentConfig, DataRecipe
from .samples import SampleMaker, write_episode


def build_component(registry: Any, kind: str, config: ComponentConfig, context: BuildContext) -> Any:
    spec = registry.get(kind, config.type, where=f"data.{kind}: ")
    return spec.build(spec.params.model_validate(config.params), context)


@dataclasses.dataclass
class _Pending:
    """A keyframe before its label is known."""

    keyframe: Keyframe
    kind: str  # "move", "interaction" or "stop"
    step: int  # index into the expert steps (movements and interactions)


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
        self.vocabulary = stages.environment.vocabulary()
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
        result = EpisodeResult(episode.episode_id, episode.task_type, expert_length=episode.expert_length,
                               shortest_path_m=episode.shortest_path_m)
        started = time.perf_counter()
        pending: list[_Pending] = []
        steps: list[ExpertStep] = []
        poses: list[Pose2D] = []
        try:
            result.stop_reason = self._trajectory(episode, result, pending, steps, poses)
            status = self.stages.environment.goal_status(stopped=result.stop_reason == "stop")
            result.success = bool(status.success)
            result.conditions_met, result.conditions_total = int(status.conditions_met), int(status.conditions_total)
            kept = result.success or self.config.keep_failed_episodes
            keyframes = self._label(pending, steps, poses) if kept else []
            counts = write_episode(self.maker, episode, keyframes, self.teacher, self.judge, self.skills)
            result.extra["data"] = counts
        except Exception:  # one broken episode is recorded, the run goes on
            result.stop_reason = "error"
            result.error = traceback.format_exc()
            result.success = False
        result.path_length_m = round(result.path_length_m, 4)
        result.duration_s = round(time.perf_counter() - started, 3)
        return result

    def _perceive(self, observation: Observation) -> tuple[Observation, Segmentation | None, SemanticMap | None]:
        now = perceive(self.stages, observation)  # exactly as the episode loop perceives
        return now.public, now.segmentation, now.semantic_map

    def _trajectory(
        self, episode: EpisodeSpec, r: EpisodeResult, pending: list[_Pending], steps: list[ExpertStep],
        poses: list[Pose2D],
    ) -> str:
        """Drive the expert to the end, keeping a keyframe per decision; returns the stop reason."""
        s = self.stages
        observation = s.environment.reset(episode)
        for kind, stage in s.on():
            if kind != "environment" and hasattr(stage, "reset"):
                stage.reset(s.view(kind, episode))
        tracker = SubgoalTracker(episode.subgoals)
        public, segmentation, semantic_map = self._perceive(observation)
        poses.append(observation.pose)
        while True:
            if r.steps >= self.limits.max_steps:
                return "max_steps"
            markers = s.marker_prompter.prompt(public, segmentation) if s.marker_prompter else None
            probe = PlannerInput(episode.instruction, observation, episode, subgoals=episode.subgoals, step=r.steps)
            reply = s.planner.decide(probe)
            r.planner_calls += 1
            decision = reply.decision
            frame = (observation, public, segmentation, semantic_map, markers)
            if decision.kind == "stop":
                if not tracker.done() and episode.subgoals[tracker.current].action == "navigate":
                    pending.append(_Pending(self._keyframe(episode, r.steps, tracker.current, frame), "stop", -1))
                return "stop"
            if decision.kind == "interaction":
                index = tracker.match(decision)
                if index is None:
                    raise RuntimeError(f"expert interaction {decision.describe()} matches no remaining subgoal")
                current = tracker.current
                if index > current and episode.subgoals[current].action == "navigate":
                    pending.append(_Pending(self._keyframe(episode, r.steps, current, frame), "stop", -1))
                subgoal_index = index
            elif decision.kind == "base_action":
                subgoal_index = tracker.current
            else:
                raise RuntimeError(f"the expert planner answered a {decision.kind!r} decision; it must act directly")
            kind = "interaction" if decision.kind == "interaction" else "move"
            pending.append(_Pending(self._keyframe(episode, r.steps, subgoal_index, frame), kind, len(steps)))
            steps.append(ExpertStep(r.steps, observation.pose, decision, subgoal_index,
                                    dict(markers.markers) if markers else {}))
            observation = s.environment.step(self._action(decision))
            r.steps += 1
            before, after = poses[-1], observation.pose
            r.path_length_m += ((after.x - before.x) ** 2 + (after.y - before.y) ** 2) ** 0.5
            poses.append(after)
            if not observation.last_action_success:
                r.failed_actions += 1
                if r.failed_actions >= self.limits.max_failed_actions:
                    return "max_failed_actions"
            elif decision.kind == "interaction":
                tracker.complete(subgoal_index)
            public, segmentation, semantic_map = self._perceive(observation)

    @staticmethod
    def _action(decision: Decision) -> Action:
        return Action(str(decision.action), object_id=decision.target_id)

    def _keyframe(self, episode: EpisodeSpec, step: int, subgoal_index: int, frame: tuple) -> Keyframe:
        """The planner input a planner would receive here, for subgoal ``subgoal_index``."""
        observation, public, segmentation, semantic_map, markers = frame
        s = self.stages
        subgoal = episode.subgoals[subgoal_index] if episode.subgoals else None
        focus = [name for name in (subgoal.target, subgoal.receptacle) if name] if subgoal else []
        rendered = s.map_renderer.render(semantic_map, focus=focus) if s.map_renderer and semantic_map else None
        north = self.north_renderer.render(semantic_map, focus=focus) if self.north_renderer and semantic_map else None
        # the prompt shows the view and the map, never depth or masks: keep a keyframe light
        light = dataclasses.replace(public, depth=np.zeros((0, 0), np.float32))
        planner_input = PlannerInput(
            instruction=episode.instruction,
            observation=light,
            episode=episode.public(),
            subgoal=subgoal,
            subgoals=episode.subgoals,
            subgoal_index=subgoal_index,
            prompted_view=markers.image if markers else None,
            markers=dict(markers.markers) if markers else {},
            semantic_map=None,  # the live map keeps changing; the rendered map is what the prompt shows
            rendered_map=rendered,
            step=step,
        )
        truth = Truth(observation.pose, tuple(s.environment.scene_objects()), dict(observation.instance_categories),
                      observation.held_object)
        return Keyframe(episode, step, subgoal_index, planner_input, truth, self.vocabulary, north_map=north)

    # -- labels ------------------------------------------------------------------------

    def _label(self, pending: list[_Pending], steps: list[ExpertStep], poses: list[Pose2D]) -> list[Keyframe]:
        """Label every pending keyframe, choose the keyframes, and give each its history."""
        c = self.config
        for item in pending:
            k = item.keyframe
            if item.kind == "stop":
                k.label = Decision(kind="stop")
            elif item.kind == "interaction":
                d = steps[item.step].decision
                k.label = Decision(kind="interaction", action=d.action, target=d.target)
            else:
                found = marker_label(steps, poses, item.step, c.lookahead, c.marker_tolerance_m, c.min_marker_distance_m)
                if found:
                    k.label, k.lookahead = Decision(kind="marker", marker_id=found[0]), found[1]
                else:
                    k.label = Decision(kind="base_action", action=steps[item.step].decision.action)
        keyed = [(p.keyframe.step, p.keyframe.label, p.keyframe.lookahead) for p in pending]
        chain = decision_chain(keyed)
        if c.keyframes == "decisions":
            chosen = chain
        else:
            moves = Counter()
            chosen = []
            for position, p in enumerate(pending):
                if p.kind == "move":
                    moves[p.keyframe.subgoal_index] += 1
                    if (moves[p.keyframe.subgoal_index] - 1) % c.stride:
                        continue
                chosen.append(position)
        keyframes = []
        for position in chosen:
            k = pending[position].keyframe
            history = [pending[j].keyframe.label for j in chain if j < position]
            k.planner_input = dataclasses.replace(k.planner_input, history=history)
            keyframes.append(k)
        return keyframes
