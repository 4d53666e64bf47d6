"""A learner that fumbles: on the way to a target it already tries the interaction that comes
next, from wherever it stands, and after a failure turns left (used to show that failed
decisions become keyframes labelled by the teacher)."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import NoParams
from step_framework.stages import StageBase
from step_framework.types import SUBGOAL_INTERACTIONS, Decision, PlannerReply


class Fumbler(StageBase):
    """The current (or, while navigating, the next) subgoal's interaction unless the last decision
    failed; else a left turn."""

    def decide(self, planner_input):
        index, subgoals = planner_input.subgoal_index, planner_input.subgoals
        aimed = [s for s in subgoals[index:index + 2] if s.action in SUBGOAL_INTERACTIONS]
        if aimed and planner_input.failure is None:
            subgoal = aimed[0]
            return PlannerReply(Decision("interaction", action=SUBGOAL_INTERACTIONS[subgoal.action],
                                         target=subgoal.aimed_at))
        return PlannerReply(Decision("base_action", action="RotateLeft"))


def build(params, context) -> Fumbler:
    return Fumbler()


@hookimpl
def step_register_stages(registry) -> None:
    registry.add("planner", "fumbler", build, params=NoParams, summary="interacts from anywhere (tests only)")
