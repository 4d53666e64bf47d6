"""Labels of Stream A (eq. 9): which answer a planner should give at each expert step.

At a movement step t the label is the marker of the farthest future pose within the look-ahead
window Δ that the current view marks: δ* = max{δ ≤ Δ | the floor point of pose t+δ lies within
``tolerance_m`` of a marker of step t}. Only poses of the same subgoal, reached by movements
alone, count, and the pose must have moved at least ``min_distance_m`` (a turn on the spot is
not a walk to a marker). Where no future pose qualifies the label is the expert's own base
action. Interaction steps are labelled with the interaction and its target, and the end of a
navigation subgoal with ``stop`` (the loop ends a subgoal when the planner says stop).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from step_framework.types import SUBGOAL_INTERACTIONS, Decision, Marker, Pose2D, Subgoal


@dataclass
class ExpertStep:
    """One expert decision: where it was taken, what was decided, for which subgoal.

    ``pose`` is the pose before the decision; ``markers`` the markers the view showed there."""

    t: int
    pose: Pose2D
    decision: Decision
    subgoal_index: int
    markers: dict[int, Marker] = field(default_factory=dict)


def marker_label(
    steps: Sequence[ExpertStep],
    poses: Sequence[Pose2D],
    t: int,
    lookahead: int,
    tolerance_m: float,
    min_distance_m: float,
) -> tuple[int, int] | None:
    """(marker id, δ*) for movement step ``t``, or None when no future pose is marked.

    ``poses[k]`` is the pose after k low-level actions; ``steps[k].t == k`` for movement steps."""
    here = steps[t]
    if not here.markers:
        return None
    ids = sorted(here.markers)
    points = [(here.markers[i].world[0], here.markers[i].world[1]) for i in ids]
    last = t
    while (
        last + 1 < len(steps)
        and last + 1 - t < lookahead
        and steps[last + 1].decision.kind == "base_action"
        and steps[last + 1].subgoal_index == here.subgoal_index
    ):
        last += 1
    for delta in range(min(lookahead, last + 1 - t, len(poses) - 1 - t), 0, -1):
        pose = poses[t + delta]
        if math.hypot(pose.x - here.pose.x, pose.y - here.pose.y) < min_distance_m:
            continue
        distance, marker_id = min((math.hypot(x - pose.x, y - pose.y), i) for (x, y), i in zip(points, ids))
        if distance <= tolerance_m:
            return marker_id, delta
    return None


class SubgoalTracker:
    """Which ground-truth subgoal an expert step belongs to.

    Movements belong to the first subgoal not yet done; an interaction completes the first
    remaining subgoal it carries out (the navigation subgoals it passes end there, with a
    ``stop``)."""

    def __init__(self, subgoals: Sequence[Subgoal]) -> None:
        self.subgoals = tuple(subgoals)
        self.index = 0

    @property
    def current(self) -> int:
        return min(self.index, max(len(self.subgoals) - 1, 0))

    def match(self, decision: Decision) -> int | None:
        """The index of the subgoal ``decision`` (an interaction) carries out, if any."""
        same_verb = [
            j for j in range(self.index, len(self.subgoals))
            if SUBGOAL_INTERACTIONS.get(self.subgoals[j].action) == decision.action
        ]
        for j in same_verb:
            if self.subgoals[j].aimed_at == decision.target:
                return j
        return same_verb[0] if same_verb else None

    def complete(self, index: int) -> None:
        self.index = max(self.index, index + 1)

    def done(self) -> bool:
        return self.index >= len(self.subgoals)


def decision_chain(keyed: Sequence[tuple[int, Decision, int | None]]) -> list[int]:
    """Positions of the decisions a planner that followed the labels would make.

    ``keyed`` holds (step, label, δ*) in trajectory order, where several labels may share a
    step (a stop then the next subgoal's interaction). After a marker label at step t the
    next decision is the first one at step ≥ t + δ*; after a stop, the next one at the same
    step; after a base action or an interaction, the first one at step t + 1."""
    chain: list[int] = []
    resume_at = 0
    for position, (step, label, delta) in enumerate(keyed):
        if step < resume_at:
            continue
        chain.append(position)
        if label.kind == "marker" and delta:
            resume_at = step + delta
        elif label.kind == "stop":
            resume_at = step
        else:
            resume_at = step + 1
    return chain
