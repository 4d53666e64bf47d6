"""What the outcome of the previous decision teaches the memory."""

from __future__ import annotations

import math

from step_framework.types import FailureCode, Interaction, ends_subgoal

from ..scene import sight
from .context import Context


def learn_from_last(ctx: Context) -> None:
    """Note where the local planner brought the agent, where an object was put, and what failed:
    an interaction (or one already done), a navigate (unreachable), a marker (blocked)."""
    inp, p, m, s = ctx.inp, ctx.params, ctx.episode, ctx.subgoal
    if not inp.history:
        return
    last = inp.history[-1]
    if last.kind == "navigate":
        m.arrived = last.target if inp.failure is None else None
    elif last.kind == "marker":
        m.arrived = None
    if m.last_put is not None and last.kind == "interaction" and last.action == Interaction.PUT.value:
        if inp.failure is None:  # it stands there now: fetching "another one" must not take it back
            obj, where = m.last_put
            placed = sight(inp.observation, inp.segmentation, obj) if inp.segmentation is not None else None
            if placed is not None and placed.world is not None and math.dist(placed.world, where) < p.placed_match_m:
                where = placed.world
            m.placed.setdefault(obj, []).append(where)
        m.last_put = None
    if inp.failure is None:
        return
    if last.kind == "interaction" and inp.failure is FailureCode.ALREADY:
        s.already = ends_subgoal(inp.subgoal, last, succeeded=True)  # it was the subgoal's own interaction
    elif last.kind == "interaction":
        s.failures += 1
        if inp.failure is FailureCode.NO_ROOM and last.target and m.last_target_world is not None:
            m.avoid.setdefault(last.target, []).append(m.last_target_world)  # try another one
    elif last.kind == "navigate" and last.target:
        s.unreachable[last.target] = s.unreachable.get(last.target, 0) + 1
    elif last.kind == "marker" and m.last_marker is not None:
        m.blocked.append(m.last_marker)
