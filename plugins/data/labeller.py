"""The on-policy teacher: the label of any visited state, and a rule that does not cheat.

At a keyframe of an on-policy round (:mod:`.driver`) the label is

* the **search teacher**'s decision (a planner that is not privileged: it reads the same
  planner input the learner does) while the subgoal's object is neither in view nor on the
  map (``meta.facts.known`` false), or while the expert would head for an instance the planner
  cannot know about; so no such label depends on where an unseen object is;
* else the **expert's advice** from the current state (the environment's ``expert_advice``:
  an earlier subgoal whose effect is missing is redone first, a stray object put down first;
  for a decomposer's subgoals that are not the episode's own, the environment aligns them):
  its interaction, its stop, or its plan projected onto the view's markers as in eq. 9 (the
  farthest pose of the plan within Δ that lies on a marker), else the plan's first move.

A stop the expert gives (the subgoal is done, or its object in reach) is the label whatever is
known: it does not say where anything is. The explorer's stop (it gives an unfinished subgoal
up), a decision outside the planner's action space (a ``navigate``, unless the round's
``label_navigate`` makes it a label for a learner that has the choice) and an expert that finds
no pose give no label: the keyframe makes no sample, and the reason is counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from step_framework.types import Decision, PlannerInput, Pose2D

from .keyframe import Keyframe
from .labels import ExpertStep, marker_label
from .params import DataConfig, OnPolicyConfig
from .teachers import thought_facts

#: The decision kinds a Stream A label may have (the planner's action space).
LABEL_KINDS = frozenset({"marker", "base_action", "interaction", "stop"})


@dataclass(frozen=True)
class Label:
    """A visited state's label.

    Attributes:
        decision: what the sample teaches (None: no label here, see ``reason``).
        act: the same decision as the teacher would execute it (an interaction names its instance).
        source: ``expert`` or ``explorer`` (the search teacher).
        reason: the expert's reason (``approach``, ``redo``, ``put_down``, ...), or for ``explorer``
            the decision's kind; without a label, why (``navigate``, ``no_path``).
        lookahead: δ* when ``decision`` is a marker.
        expert_action: the low-level action the expert would take here (None under the explorer).
    """

    decision: Decision | None
    act: Decision | None
    source: str
    reason: str
    lookahead: int | None = None
    expert_action: str | None = None


def known_instances(keyframe: Keyframe, radius_m: float) -> set[int]:
    """Instances the planner could know about: those in the view, and those of a category the
    map labels whose box lies within ``radius_m`` of the label's point."""
    known = set(keyframe.truth.visible)
    rendered = keyframe.rendered_map
    if rendered is not None:
        for label in rendered.labels:
            x, y = label.world
            for obj in keyframe.truth.objects:
                dx = max(obj.lo[0] - x, 0.0, x - obj.hi[0])
                dy = max(obj.lo[1] - y, 0.0, y - obj.hi[1])
                if obj.category == label.category and math.hypot(dx, dy) <= radius_m:
                    known.add(obj.instance_id)
    return known


class Labeller:
    """Labels the keyframes of one worker's on-policy episodes.

    ``environment`` offers ``expert_advice`` and ``category_of`` (privileged, the data engine's
    own); ``explorer`` (the search teacher) is a built planner stage that is not privileged."""

    def __init__(self, environment: Any, explorer: Any, config: DataConfig) -> None:
        if config.onpolicy is None:
            raise ValueError("the on-policy labeller needs data.onpolicy")
        self.environment = environment
        self.explorer = explorer
        self.config = config
        self.onpolicy: OnPolicyConfig = config.onpolicy

    def reset(self, public_episode: Any) -> None:
        if hasattr(self.explorer, "reset"):
            self.explorer.reset(public_episode)

    def label(self, keyframe: Keyframe, seen: PlannerInput) -> Label:
        """The label at ``keyframe``; ``seen`` is the live planner input the search teacher reads."""
        facts, _ = thought_facts(keyframe)
        known = known_instances(keyframe, self.onpolicy.known_radius_m)
        # in the decomposition the planner works from (the environment aligns another one than the episode's own)
        advice = self.environment.expert_advice(keyframe.subgoal_index, known, subgoals=keyframe.subgoals)
        if advice.kind == "stop":  # the subgoal is done: true wherever its object is
            return self._expert(keyframe, advice)
        hidden = advice.target not in known
        if (facts.target is not None and not facts.known) or hidden:
            return self._explore(seen)
        return self._expert(keyframe, advice)

    def _explore(self, seen: PlannerInput) -> Label:
        decision = self.explorer.decide(seen).decision
        kinds = LABEL_KINDS | {"navigate"} if self.onpolicy.label_navigate else LABEL_KINDS
        if decision.kind not in kinds or decision.kind == "stop":  # a stop here gives up an unfinished subgoal
            return Label(None, decision, "explorer", decision.kind)
        d = decision
        return Label(Decision(kind=d.kind, marker_id=d.marker_id, action=d.action, target=d.target), d, "explorer", d.kind)

    def _expert(self, keyframe: Keyframe, advice: Any) -> Label:
        first = advice.action.name if advice.action is not None else None
        if advice.kind == "stop":
            stop = Decision(kind="stop")
            return Label(stop, stop, "expert", advice.reason, expert_action="stop")
        if advice.kind == "interaction":
            target = self.environment.category_of(advice.action.object_id)
            act = Decision(kind="interaction", action=first, target=target, target_id=advice.action.object_id)
            return Label(Decision(kind="interaction", action=first, target=target), act, "expert", advice.reason,
                         expert_action=first)
        if advice.kind != "move":
            return Label(None, None, "expert", advice.reason)
        c = self.config
        index = keyframe.subgoal_index
        markers = dict(keyframe.planner_input.markers)
        steps = [ExpertStep(k, Pose2D(*advice.poses[k]), Decision(kind="base_action", action=a.name), index,
                            markers if k == 0 else {}) for k, a in enumerate(advice.plan)]
        poses = [Pose2D(*p) for p in advice.poses]
        found = marker_label(steps, poses, 0, c.lookahead, c.marker_tolerance_m, c.min_marker_distance_m)
        if found:
            decision = Decision(kind="marker", marker_id=found[0])
            return Label(decision, decision, "expert", advice.reason, lookahead=found[1], expert_action=first)
        decision = Decision(kind="base_action", action=first)
        return Label(decision, decision, "expert", advice.reason, expert_action=first)
