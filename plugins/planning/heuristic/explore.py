"""Looking for the unknown: scanning in place, the marker towards unexplored space, blind steps."""

from __future__ import annotations

import math

import numpy as np

from step_framework.types import Decision

from ..scene import clear_ahead, frontier_cells, marker_xy, unexplored_near
from .context import Context
from .moves import level_camera, move_ahead, rotate_left
from .routes import is_blocked


def explore(ctx: Context) -> Decision:
    """Level the camera, look around once, then walk to the marker that leads to the most
    unexplored space (without markers: step ahead while the way is clear)."""
    inp, p, m = ctx.inp, ctx.params, ctx.episode
    level = level_camera(ctx)
    if level is not None:
        return level
    if m.scans < p.max_scan_rotations:
        m.scans += 1
        ctx.think(f"I look around first (turn {m.scans} of {p.max_scan_rotations}) to map the room.")
        return rotate_left()
    if not inp.markers:
        if inp.prompted_view is None and inp.observation.depth.size:
            return step_blind(ctx)
        ctx.think("No markers are on the floor ahead (facing an obstacle); I turn left.")
        return rotate_left()
    ctx.subgoal.explores += 1
    sm = inp.semantic_map if inp.rendered_map is not None else None  # only a map the planner was shown
    frontier = frontier_cells(sm) if sm is not None else np.zeros((0, 2))
    pose = inp.observation.pose
    best: tuple[float, int, int, float] | None = None
    for marker_id, marker in inp.markers.items():
        mx, my = marker_xy(marker)
        if is_blocked(ctx, mx, my):
            continue
        unknown = unexplored_near(sm, mx, my, p.frontier_radius_m) if sm is not None else 0
        to_frontier = float(np.min(np.hypot(frontier[:, 0] - mx, frontier[:, 1] - my))) if len(frontier) else 0.0
        revisit = sum(1 for wx, wy in m.walked if math.hypot(wx - mx, wy - my) < p.revisit_radius_m)
        reach = math.hypot(mx - pose.x, my - pose.y)
        score = unknown * sm.resolution**2 if sm is not None else 0.0
        pull = p.explore_reach_weight * reach - p.explore_frontier_weight * to_frontier
        score += pull - p.explore_revisit_penalty * revisit
        if best is None or score > best[0]:
            best = (score, marker_id, unknown, to_frontier)
    if best is None:
        ctx.think("Every marker in view led nowhere before; I turn left to look elsewhere.")
        return rotate_left()
    _, marker_id, unknown, to_frontier = best
    if unknown:
        why = f"{unknown} unexplored cells lie within {p.frontier_radius_m:.1f} m of it"
    elif len(frontier):
        why = f"it is {to_frontier:.1f} m from the nearest frontier of the explored area"
    else:
        why = "it is the farthest new place on the floor ahead"
    ctx.think(f"To find the target I explore: marker {marker_id}, because {why}.")
    return Decision("marker", marker_id=marker_id)


def step_blind(ctx: Context) -> Decision:
    """Exploration without markers: step ahead when the floor ahead is clear, else turn."""
    clear = clear_ahead(ctx.inp)
    if clear > ctx.params.explore_clear_m:
        ctx.think(f"The way ahead is clear for {clear:.1f} m; I move ahead.")
        return move_ahead()
    ctx.think(f"Something is {clear:.1f} m ahead; I turn left.")
    return rotate_left()
