"""The turning planner of the first CONTRIBUTING.md (step-framework 0.1.0), unchanged, plus two
stages that return a type their protocol does not allow (the contract test's failures)."""

from pydantic import BaseModel, ConfigDict, Field

from step_framework import hookimpl
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Decision, PlannerInput


class TurnParams(BaseModel):
    """Parameters of the turning planner."""
    model_config = ConfigDict(extra="forbid")
    turns: int = Field(4, ge=1, description="turns before it stops")


class TurnPlanner(StageBase):
    """Turns left `turns` times, then stops."""
    def __init__(self, params: TurnParams, context: BuildContext) -> None:
        self.params, self.count = params, 0
    def reset(self, episode) -> None:
        self.count = 0
    def decide(self, planner_input: PlannerInput) -> Decision:
        self.count += 1
        if self.count > self.params.turns:
            return Decision(kind="stop", reasoning="looked around")
        return Decision(kind="base_action", action="RotateLeft", reasoning="scanning")


class SpokenPlanner(StageBase):
    """Answers with the action's name as text: not a PlannerReply."""
    def __init__(self, params: BaseModel, context: BuildContext) -> None:
        pass
    def decide(self, planner_input: PlannerInput) -> str:
        return "RotateLeft"


class SentenceDecomposer(StageBase):
    """Answers with the instruction itself: not a list of Subgoal."""
    def __init__(self, params: BaseModel, context: BuildContext) -> None:
        pass
    def decompose(self, episode) -> str:
        return episode.instruction


@hookimpl
def step_register_stages(registry):
    registry.add("planner", "turn", TurnPlanner, params=TurnParams, summary="turns in place, then stops")
    registry.add("planner", "spoken", SpokenPlanner, summary="answers with text")
    registry.add("task_decomposer", "sentence", SentenceDecomposer, summary="answers with the instruction")
