"""Getting to a particular place: the marker towards it, navigate to it, or turn towards it."""

from __future__ import annotations

import math

import numpy as np

from step_framework.types import Decision, PlannerInput

from ..scene import direction_words, instances_on_map, marker_xy, relative_bearing
from .context import Context
from .memory import Point
from .moves import turn_towards


def bearing_to(inp: PlannerInput, where: Point) -> float:
    """Bearing of ``where`` from the agent (degrees, positive = left)."""
    pose = inp.observation.pose
    return relative_bearing(pose.x, pose.y, pose.heading_deg, where[0], where[1])


def is_blocked(ctx: Context, x: float, y: float) -> bool:
    """Whether (x, y) is next to a marker point the local planner could not reach."""
    radius = ctx.params.blocked_radius_m
    return any(math.hypot(x - bx, y - by) < radius for bx, by in ctx.episode.blocked)


def marker_towards(ctx: Context, goal: Point, own_distance: float) -> tuple[int, float] | None:
    """The marker nearest the stand-off distance from ``goal`` that gets the agent closer:
    (marker id, its distance to the goal)."""
    p = ctx.params
    best: tuple[float, int, float] | None = None
    for marker_id, marker in ctx.inp.markers.items():
        mx, my = marker_xy(marker)
        if is_blocked(ctx, mx, my):
            continue
        gap = math.hypot(mx - goal[0], my - goal[1])
        if gap > own_distance - p.marker_min_gain_m:
            continue
        score = abs(gap - p.marker_standoff_m) + (p.marker_too_close_penalty if gap < p.marker_too_close_m else 0.0)
        if best is None or score < best[0]:
            best = (score, marker_id, gap)
    return (best[1], best[2]) if best else None


def nearest_is(ctx: Context, category: str, where: Point) -> bool:
    """Whether the map's nearest region of ``category`` is the one at ``where`` (so navigate,
    which goes to the nearest, goes there)."""
    inp = ctx.inp
    if inp.semantic_map is None:
        return False
    pose = inp.observation.pose
    nearest = instances_on_map(inp.semantic_map, category, pose.x, pose.y)
    if not nearest:
        return False
    region = np.asarray(nearest[0][0])
    others = instances_on_map(inp.semantic_map, category, where[0], where[1])
    return bool(others) and float(np.linalg.norm(np.asarray(others[0][0]) - region)) < ctx.params.region_match_m


def may_navigate(ctx: Context, category: str) -> bool:
    """Whether navigate to ``category`` is on (``params.navigate``) and has not failed too often
    for this subgoal."""
    return ctx.params.navigate and ctx.subgoal.unreachable.get(category, 0) < ctx.params.max_navigate_failures


def go_to(ctx: Context, category: str, where: Point, distance: float) -> Decision:
    """Head for one particular place: a marker towards it, else turn towards it."""
    choice = marker_towards(ctx, where, distance)
    if choice is not None:
        ctx.think(f"Marker {choice[0]} leads towards that {category} ({choice[1]:.1f} m from it).")
        return Decision("marker", marker_id=choice[0])
    bearing = bearing_to(ctx.inp, where)
    ctx.think(f"No marker leads there; I turn {direction_words(bearing)} towards it.")
    return turn_towards(bearing)
