"""Test-only planners that record what they are shown of each episode (one plain, one privileged)."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.stages import StageBase
from step_framework.types import Decision, PlannerReply

SEEN: list[tuple[str, object]] = []
#: The vocabulary each planner's factory was given, by planner name.
VOCABULARIES: dict[str, object] = {}


class Peek(StageBase):
    """Records the stages its factory was shown, the episode it is reset with and the one in
    each planner input, then stops."""

    def __init__(self, name: str, context) -> None:
        self.name = name
        SEEN.append((f"{name}.build", sorted(context.stages)))
        VOCABULARIES[name] = context.vocabulary()
        try:
            context.registry.get("environment", context.stage_types["environment"])
            SEEN.append((f"{name}.can_build_environment", True))
        except Exception:
            SEEN.append((f"{name}.can_build_environment", False))

    def reset(self, episode) -> None:
        SEEN.append((f"{self.name}.reset", episode))

    def decide(self, planner_input) -> PlannerReply:
        SEEN.append((f"{self.name}.decide", planner_input.episode))
        observation = planner_input.observation
        has_ids = observation.instance_ids is not None or bool(observation.instance_categories)
        SEEN.append((f"{self.name}.ground_truth_ids", has_ids))
        return PlannerReply(Decision("stop"))


@hookimpl
def step_register_stages(registry) -> None:
    registry.add("planner", "peek", lambda p, c: Peek("peek", c), summary="records what it sees (tests)")
    registry.add("planner", "peek_privileged", lambda p, c: Peek("privileged", c), privileged=True, oracle="peeking",
                 summary="records what it sees, with ground truth (tests)")
