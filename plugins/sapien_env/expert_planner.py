"""The ``expert`` planner: replays the environment's privileged expert, one action per decision."""

from __future__ import annotations

from pydantic import BaseModel

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Decision, EpisodeSpec, PlannerInput, PlannerReply

from .environment import SapienEnvironment


class ExpertPlanner(StageBase):
    """Asks the sapien environment for the expert's next action; says "stop" when it is done."""

    def __init__(self, environment: SapienEnvironment) -> None:
        self.environment = environment

    def reset(self, episode: EpisodeSpec) -> None:
        """Nothing to forget: the expert lives in the environment's episode."""

    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        action = self.environment.expert_next_action()
        if action is None:
            return PlannerReply(Decision(kind="stop"), reasoning="expert: task done")
        if action.is_interaction:
            assert action.object_id is not None
            target = self.environment.category_of(action.object_id)
            decision = Decision(kind="interaction", action=action.name, target=target, target_id=action.object_id)
            return PlannerReply(decision, reasoning="expert")
        return PlannerReply(Decision(kind="base_action", action=action.name), reasoning="expert")


def build(params: BaseModel, context: BuildContext) -> ExpertPlanner:
    """Factory of the ``expert`` planner; needs the ``sapien`` environment."""
    env = context.stages.get("environment")
    if not isinstance(env, SapienEnvironment):
        kind = context.stage_types.get("environment")
        got = f"environment '{kind}' ({type(env).__name__})" if kind else f"a {type(env).__name__}"
        raise UserError(
            f"planner 'expert' needs the 'sapien' environment, got {got}",
            hint="use `environment: {type: sapien}` in the recipe, or choose another planner type",
        )
    return ExpertPlanner(env)
