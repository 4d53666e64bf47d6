"""Acting on a target in reach: the subgoal's interaction, or what makes it possible."""

from __future__ import annotations

from step_framework.types import SUBGOAL_INTERACTIONS, Decision, FailureCode, Interaction, Subgoal

from ..scene import Sighting
from .context import Context
from .moves import look


def interact(ctx: Context, subgoal: Subgoal, target: str, seen: Sighting) -> Decision:
    """The interaction that completes ``subgoal`` on ``target``; first open a closed receptacle,
    or tilt the camera after it was not visible; give up after too many failures."""
    inp, p, s = ctx.inp, ctx.params, ctx.subgoal
    action = SUBGOAL_INTERACTIONS.get(subgoal.action)
    if action is None:
        ctx.think(f"I do not know how to '{subgoal.action}'; skipping it.")
        return Decision("stop")
    if s.failures > p.max_interaction_retries:
        ctx.think(f"{action} on {target} failed {s.failures} times; I give this subgoal up.")
        return Decision("stop")
    if inp.failure is FailureCode.CLOSED and target in ctx.vocabulary.openable and action == Interaction.PUT.value:
        ctx.think(f"The {target} is closed; I open it first.")
        return Decision("interaction", action=Interaction.OPEN.value, target=target, target_pixel=seen.pixel)
    if s.failures and s.failures % 2 == 1 and s.tilts < p.max_retry_tilts and inp.failure is FailureCode.NOT_VISIBLE:
        # Retry from a better view: tilt towards the target's row in the image.
        tilt = look(ctx, down=seen.pixel[1] > inp.observation.height / 2)
        s.tilts += 1
        if tilt is not None:
            ctx.think(f"The last {action} failed; I tilt the camera ({tilt.action}) to see {target} better.")
            return tilt
    ctx.think(f"{target} is within reach ({seen.range_m:.1f} m from the camera), so I {action} it.")
    ctx.episode.last_target_world = seen.world
    if action == Interaction.PUT.value and subgoal.target and seen.world is not None:
        ctx.episode.last_put = (subgoal.target, seen.world)
    return Decision("interaction", action=action, target=target, target_pixel=seen.pixel)
