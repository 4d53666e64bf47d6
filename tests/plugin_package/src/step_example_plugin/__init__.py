"""A third-party planner for the STEP framework: walk ahead, turn left when blocked, stop after N moves."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from step_framework import hookimpl
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Decision, EpisodeSpec, PlannerInput, PlannerReply


class WallFollowerParams(BaseModel):
    """Parameters of the wall follower."""

    model_config = ConfigDict(extra="forbid")
    moves: int = Field(8, ge=1, description="decisions before it stops")


class WallFollower(StageBase):
    """Moves ahead until an action fails, then turns left; stops after ``moves`` decisions."""

    def __init__(self, params: WallFollowerParams, context: BuildContext) -> None:
        self.params = params
        self.count = 0

    def reset(self, episode: EpisodeSpec) -> None:
        self.count = 0

    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        self.count += 1
        if self.count > self.params.moves:
            return PlannerReply(Decision(kind="stop"), reasoning="walked enough")
        if not planner_input.observation.last_action_success:
            return PlannerReply(Decision(kind="base_action", action="RotateLeft"), reasoning="blocked, turning left")
        return PlannerReply(Decision(kind="base_action", action="MoveAhead"), reasoning="path ahead looks free")


@hookimpl
def step_register_stages(registry) -> None:
    registry.add(
        "planner",
        "wall_follower",
        "step_example_plugin:WallFollower",
        params=WallFollowerParams,
        summary="walk ahead, turn left when blocked",
    )
