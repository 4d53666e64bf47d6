"""Getting to the target: one in view but out of reach, one on the map, or one still unknown."""

from __future__ import annotations

from step_framework.types import Decision

from ..scene import MapTarget, Sighting, clear_ahead, direction_words
from .context import Context
from .explore import explore
from .moves import look, move_ahead, turn_towards
from .routes import go_to, marker_towards, may_navigate, nearest_is
from .search import search_containers, usual_place
from .targets import places_to_skip, will_pick_up


def approach(ctx: Context, target: str, seen: Sighting | None, mapped: MapTarget | None) -> Decision:
    """The next decision towards a target that is not in reach."""
    inp, p = ctx.inp, ctx.params
    if inp.prompted_view is None:
        return approach_blind(ctx, target, seen)
    if seen is not None and seen.world is not None:
        return _towards_seen(ctx, target, seen)
    if mapped is not None:
        decision = _towards_mapped(ctx, target, seen, mapped)
        if decision is not None:
            return decision
    elif seen is None and ctx.episode.scans >= p.max_scan_rotations:
        prior = usual_place(ctx, target)
        if prior is not None:
            return prior
        if (
            target in ctx.vocabulary.pickupable
            and will_pick_up(inp, target)
            and ctx.subgoal.explores >= p.search_after_explores
        ):
            search = search_containers(ctx, target)
            if search is not None:
                return search
    return explore(ctx)


def _towards_seen(ctx: Context, target: str, seen: Sighting) -> Decision:
    """A visible target out of reach: the marker at a stand-off from it, else navigate or turn/step."""
    inp = ctx.inp
    assert seen.world is not None
    choice = marker_towards(ctx, seen.world, seen.distance_m)
    if choice is not None:
        marker_id, gap = choice
        ctx.think(
            f"Marker {marker_id} is the marker closest to the {target} at a safe stand-off "
            f"({gap:.1f} m from it), so walking there brings it within reach."
        )
        return Decision("marker", marker_id=marker_id)
    idle = bool(inp.history) and inp.history[-1].kind == "navigate" and inp.history[-1].target == target \
        and ctx.episode.last_step == inp.step
    if inp.semantic_map is not None and may_navigate(ctx, target) and not idle:
        ctx.think(f"No marker gets me closer; I walk to the {target} on the map.")
        return Decision("navigate", target=target)
    if abs(seen.bearing_deg) > ctx.params.aim_tolerance_deg:
        ctx.think(f"Walking there did not bring me closer; I turn {direction_words(seen.bearing_deg)} to face it.")
        return turn_towards(seen.bearing_deg)
    ctx.think("It is straight ahead, just out of reach; I step forward.")
    return move_ahead()


def _towards_mapped(ctx: Context, target: str, seen: Sighting | None, mapped: MapTarget) -> Decision | None:
    """A target on the map: navigate there, or once next to it get it into view (None: explore)."""
    p, s = ctx.params, ctx.subgoal
    # Close on the map and brought here by the local planner (not through a wall).
    near = mapped.distance_m <= max(p.navigate_done_m, p.reach_m) + p.near_margin_m and ctx.episode.arrived == target
    if not near and not may_navigate(ctx, target):
        ctx.think(f"The local planner finds no path to the {target} on the map; I head towards it." if p.navigate
                  else f"The {target} is on the map; I head towards it.")
        s.unreachable[target] = 0 if s.near_tries > p.unreachable_retry_after else s.unreachable.get(target, 0)
        s.near_tries += 1
        return go_to(ctx, target, mapped.world, mapped.distance_m)
    if near:
        return _next_to_mapped(ctx, target, seen, mapped)
    if may_navigate(ctx, target):
        if places_to_skip(ctx, ctx.inp.subgoal, target) and not nearest_is(ctx, target, mapped.world):
            return go_to(ctx, target, mapped.world, mapped.distance_m)
        ctx.think(f"I walk to the {target} on the map; the local planner finds the path.")
        return Decision("navigate", target=target)
    ctx.think(f"The way to the {target} is blocked on the map; I explore instead.")
    return None


def _next_to_mapped(ctx: Context, target: str, seen: Sighting | None, mapped: MapTarget) -> Decision:
    """Next to a mapped target that is not in view: face it, look down then up, try a marker
    next to it; else give that place up and explore."""
    p, s = ctx.params, ctx.subgoal
    s.near_tries += 1
    if abs(mapped.bearing_deg) > p.face_tolerance_deg and s.turns_to_face < p.max_turns_to_face:
        s.turns_to_face += 1
        ctx.think(f"It is close but {direction_words(mapped.bearing_deg)}; I turn to face it.")
        return turn_towards(mapped.bearing_deg)
    if seen is None and s.looked < p.max_near_looks_down:
        s.looked += 1
        tilt = look(ctx, down=True)
        if tilt is not None:
            ctx.think("It should be right in front of me but is not in view; I look down.")
            return tilt
    if seen is None and s.looked < p.max_near_looks_down + p.max_near_looks_up:
        s.looked += 1
        tilt = look(ctx, down=False)
        if tilt is not None:
            ctx.think("Looking down did not show it; I look up.")
            return tilt
    choice = marker_towards(ctx, mapped.world, mapped.distance_m + p.near_marker_slack_m)
    if choice is not None and s.near_tries <= p.max_near_tries:
        ctx.think(f"I try it from marker {choice[0]}, {choice[1]:.1f} m from where the map has it.")
        return Decision("marker", marker_id=choice[0])
    s.near_tries, s.looked, s.turns_to_face = 0, 0, 0
    if target in ctx.vocabulary.pickupable:
        ctx.think(f"The {target} the map shows here stays out of view; I look for another one.")
        ctx.episode.avoid.setdefault(target, []).append(mapped.world)
    else:
        ctx.think(f"I cannot get the {target} into view from here; I move elsewhere.")
        s.unreachable[target] = 0
    return explore(ctx)


def approach_blind(ctx: Context, target: str, seen: Sighting | None) -> Decision:
    """Without markers: turn towards a visible target and step ahead while the way is clear."""
    if seen is None:
        return explore(ctx)
    if abs(seen.bearing_deg) > ctx.params.face_tolerance_deg:
        ctx.think(f"The {target} is {direction_words(seen.bearing_deg)}; I turn towards it.")
        return turn_towards(seen.bearing_deg)
    clear = clear_ahead(ctx.inp)
    if clear > ctx.params.approach_clear_m:
        ctx.think(f"The {target} is ahead and the floor is clear for {clear:.1f} m; I move ahead.")
        return move_ahead()
    turn = turn_towards(seen.bearing_deg, left_if_ahead=True)
    ctx.think(f"Something blocks the way {clear:.1f} m ahead; I turn ({turn.action}) to go around.")
    return turn
