"""The subgoal's target: which category it is, where it is known to be, which places to skip."""

from __future__ import annotations

from step_framework.types import PlannerInput, Subgoal

from ..scene import MapTarget, Sighting, direction_words, locate_on_map
from .context import Context
from .memory import Point


def target_of(subgoal: Subgoal) -> str | None:
    """The category a subgoal's last step acts on (:attr:`Subgoal.aimed_at`)."""
    return subgoal.aimed_at


def places_to_skip(ctx: Context, subgoal: Subgoal | None, target: str) -> list[Point]:
    """Places of ``target`` to skip: ones that proved useless, and — when fetching another one
    (navigate X, pickup X after X was put somewhere) — the ones it put down itself."""
    inp, m = ctx.inp, ctx.episode
    avoid = list(m.avoid.get(target, []))
    fetching = subgoal is not None and (
        subgoal.action == "navigate"
        or (
            subgoal.action == "pickup"
            and inp.subgoal_index > 0
            and inp.subgoals[inp.subgoal_index - 1].action == "navigate"
            and inp.subgoals[inp.subgoal_index - 1].target == target
        )
    )
    if fetching:
        avoid += m.placed.get(target, [])
    return avoid


def on_map(inp: PlannerInput, target: str, avoid: list[Point]) -> MapTarget | None:
    """The target on the map — only when the planner was shown the map."""
    if inp.semantic_map is None or inp.rendered_map is None:
        return None
    return locate_on_map(inp.semantic_map, inp.rendered_map, target, inp.observation, avoid)


def will_pick_up(inp: PlannerInput, target: str) -> bool:
    """Whether a remaining subgoal picks ``target`` up (an ObjectNav target is never hidden)."""
    return any(s.action == "pickup" and s.target == target for s in inp.subgoals[inp.subgoal_index :]) or (
        inp.subgoal is not None and inp.subgoal.action == "pickup"
    )


def where_words(target: str, seen: Sighting | None, mapped: MapTarget | None) -> str:
    """A sentence saying where the target is: in view, on the map, or unknown."""
    if seen is not None:
        return (
            f"{target} is in view {seen.distance_m:.1f} m away, {direction_words(seen.bearing_deg)} "
            f"({seen.bearing_deg:+.0f}°, {seen.range_m:.1f} m from the camera)."
        )
    if mapped is not None:
        where = f"labelled at ({mapped.label_pixel[0]:.0f}, {mapped.label_pixel[1]:.0f}) on the map" \
            if mapped.label_pixel else "on the map"
        return (
            f"{target} is not in view but is {where}, {mapped.distance_m:.1f} m "
            f"{direction_words(mapped.bearing_deg)} of me ({mapped.bearing_deg:+.0f}°)."
        )
    return f"{target} is neither in view nor on the map yet."
