"""The data engine's observer of the episode loop: a keyframe per expert decision, then its label.

:class:`KeyframeObserver` watches one episode that :class:`~step_framework.loop.EpisodeRunner`
drives with the privileged expert as the planner. At each decision it keeps the planner input
a planner would receive there, for the ground-truth subgoal the step belongs to (the expert
reads no prompt, so the loop's own input is only where the perception comes from); after each
action it keeps the pose. Once the episode is over, :meth:`KeyframeObserver.keyframes` labels
them (eq. 9), chooses the ones the recipe asks for and gives each the history of a planner that
followed the labels.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Any

import numpy as np

from step_framework.loop import Stages
from step_framework.observer import EpisodeObserver
from step_framework.types import (
    Action,
    Decision,
    EpisodeSpec,
    Observation,
    PlannerInput,
    PlannerReply,
    Pose2D,
    RenderedMap,
    Subgoal,
)
from step_framework.vocabulary import Vocabulary

from .keyframe import Keyframe, Truth
from .labels import ExpertStep, SubgoalTracker, decision_chain, marker_label
from .params import DataConfig
from .sight import sight_at
from .visits import floor_xy


@dataclasses.dataclass
class _Pending:
    """A keyframe before its label is known."""

    keyframe: Keyframe
    kind: str  # "move", "interaction" or "stop"
    step: int  # index into the expert steps (movements and interactions)


class KeyframeObserver(EpisodeObserver):
    """Keeps one expert episode's keyframes, steps and poses, and labels them at its end.

    ``stages`` are the run's stages; the map renderer among them is the observer's own (the
    loop runs without it, and the observer resets it). The planner is privileged (``step-data``
    checks it), so the planner input's observation carries the ground truth the keyframe's
    :class:`Truth` needs."""

    def __init__(self, stages: Stages, config: DataConfig, vocabulary: Vocabulary, north_renderer: Any) -> None:
        self.stages = stages
        self.config = config
        self.vocabulary = vocabulary
        self.north_renderer = north_renderer
        self.pending: list[_Pending] = []
        self.steps: list[ExpertStep] = []
        self.poses: list[Pose2D] = []  # poses[k]: after k low-level actions
        self.tracker = SubgoalTracker(())
        self._acting: tuple[Decision, int] | None = None  # the decision being executed, its subgoal

    def episode_start(self, episode: EpisodeSpec, observation: Observation) -> None:
        renderer = self.stages.map_renderer  # ours: the data engine runs the loop without it
        if renderer is not None and hasattr(renderer, "reset"):
            renderer.reset(self.stages.view("map_renderer", episode))
        self.tracker = SubgoalTracker(episode.subgoals)
        self.poses.append(observation.pose)

    def after_decision(self, episode: EpisodeSpec, planner_input: PlannerInput, reply: PlannerReply) -> None:
        decision, tracker, step = reply.decision, self.tracker, planner_input.step
        if decision.kind == "stop":
            if not tracker.done() and episode.subgoals[tracker.current].action == "navigate":
                self._keep(episode, planner_input, tracker.current, "stop", -1)
            return
        if decision.kind == "interaction":
            index = tracker.match(decision)
            if index is None:
                raise RuntimeError(f"expert interaction {decision.describe()} matches no remaining subgoal")
            current = tracker.current
            if index > current and episode.subgoals[current].action == "navigate":
                self._keep(episode, planner_input, current, "stop", -1)
            subgoal_index = index
        elif decision.kind == "base_action":
            subgoal_index = tracker.current
        else:
            raise RuntimeError(f"the expert planner answered a {decision.kind!r} decision; it must act directly")
        kind = "interaction" if decision.kind == "interaction" else "move"
        self._keep(episode, planner_input, subgoal_index, kind, len(self.steps))
        self.steps.append(ExpertStep(step, planner_input.observation.pose, decision, subgoal_index,
                                     dict(planner_input.markers)))
        self._acting = (decision, subgoal_index)

    def after_action(self, episode: EpisodeSpec, action: Action, observation: Observation) -> None:
        self.poses.append(observation.pose)
        if self._acting is None:
            raise RuntimeError("the loop acted without an expert decision")
        decision, subgoal_index = self._acting
        if observation.last_action_success and decision.kind == "interaction":
            self.tracker.complete(subgoal_index)

    def _keep(self, episode: EpisodeSpec, seen: PlannerInput, subgoal_index: int, kind: str, step: int) -> None:
        self.pending.append(_Pending(self._keyframe(episode, seen, subgoal_index), kind, step))

    def _keyframe(self, episode: EpisodeSpec, seen: PlannerInput, subgoal_index: int) -> Keyframe:
        """The planner input a planner would receive at ``seen``, for subgoal ``subgoal_index``."""
        subgoal = episode.subgoals[subgoal_index] if episode.subgoals else None
        renderer = self.stages.map_renderer
        shown = seen.semantic_map
        rendered = renderer.render(shown, focus=focus_of(subgoal)) if renderer and shown is not None else None
        return make_keyframe(self.stages, episode, seen, subgoal_index, self.vocabulary, self.north_renderer,
                             observation=seen.observation, rendered=rendered)

    # -- labels ------------------------------------------------------------------------

    def keyframes(self) -> list[Keyframe]:
        """Label every kept keyframe, choose the keyframes, and give each its history."""
        c, pending, steps = self.config, self.pending, self.steps
        for item in pending:
            k = item.keyframe
            if item.kind == "stop":
                k.label = Decision(kind="stop")
            elif item.kind == "interaction":
                d = steps[item.step].decision
                k.label = Decision(kind="interaction", action=d.action, target=d.target)
            else:
                found = marker_label(steps, self.poses, item.step, c.lookahead, c.marker_tolerance_m,
                                     c.min_marker_distance_m)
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
            k.visited = tuple(floor_xy(pending[j].keyframe.planner_input.observation.pose) for j in chain if j < position)
            keyframes.append(k)
        return keyframes


def focus_of(subgoal: Subgoal | None) -> list[str]:
    """The categories a map rendered for ``subgoal`` focuses on (its target and receptacle)."""
    return [name for name in (subgoal.target, subgoal.receptacle) if name] if subgoal else []


def make_keyframe(
    stages: Stages,
    episode: EpisodeSpec,
    seen: PlannerInput,
    subgoal_index: int,
    vocabulary: Vocabulary,
    north_renderer: Any,
    *,
    observation: Observation,
    rendered: RenderedMap | None,
    as_visited: bool = False,
) -> Keyframe:
    """The keyframe at ``seen`` for subgoal ``subgoal_index``: the planner input with ``rendered``
    as its map, kept light (with ``as_visited`` it keeps the history and the last outcome the loop
    gave it, and the subgoals the loop's decomposer gave, which on-policy rounds may take from a
    decomposer other than the oracle), and the ground truth from ``observation`` (the
    environment's, ids included)."""
    if as_visited:
        subgoal, subgoals = seen.subgoal, seen.subgoals
    else:
        subgoal, subgoals = (episode.subgoals[subgoal_index] if episode.subgoals else None), episode.subgoals
    semantic_map = seen.semantic_map
    north = north_renderer.render(semantic_map, focus=focus_of(subgoal)) if north_renderer and semantic_map else None
    # the prompt shows the view and the map, never depth or masks: keep a keyframe light
    light = dataclasses.replace(seen.observation.without_ground_truth(), depth=np.zeros((0, 0), np.float32))
    planner_input = PlannerInput(
        instruction=episode.instruction,
        observation=light,
        episode=episode.public(),
        subgoal=subgoal,
        subgoals=subgoals,
        subgoal_index=subgoal_index,
        prompted_view=seen.prompted_view,
        markers=dict(seen.markers),
        semantic_map=None,  # the live map keeps changing; the rendered map is what the prompt shows
        rendered_map=rendered,
        history=list(seen.history) if as_visited else [],
        failure=seen.failure if as_visited else None,
        feedback=seen.feedback if as_visited else "",
        step=seen.step,
    )
    truth = Truth(observation.pose, tuple(stages.environment.scene_objects()), dict(observation.instance_categories),
                  observation.held_object)
    return Keyframe(episode, seen.step, subgoal_index, planner_input, truth, vocabulary, north_map=north,
                    sight=sight_at(dataclasses.replace(seen, subgoal=subgoal)))
