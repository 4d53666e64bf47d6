"""Looking where an unseen object may be: the usual places, and inside closed containers."""

from __future__ import annotations

import math

from step_framework.types import Decision, Interaction, Subgoal

from ..scene import Sighting, direction_words, instances_on_map, sight
from .context import Context
from .memory import Point
from .moves import level_camera, look, rotate_left, turn_towards
from .routes import bearing_to, go_to, marker_towards, may_navigate, nearest_is
from .targets import will_pick_up


def usual_place(ctx: Context, target: str) -> Decision | None:
    """Go and look at the nearest mapped place where ``target`` usually is, not yet checked."""
    inp, p, m, h = ctx.inp, ctx.params, ctx.episode, ctx.vocabulary
    if inp.semantic_map is None or inp.rendered_map is None:
        return None
    pose = inp.observation.pose
    usual = h.usual_places.get(target, ())
    if inp.history and inp.history[-1].kind == "navigate" and inp.history[-1].target in usual:
        # just went to look at one: it did not show the target
        here = instances_on_map(inp.semantic_map, inp.history[-1].target, pose.x, pose.y)
        if here and here[0][1] < p.checked_arrival_m:
            m.checked.append(here[0][0])
    options: list[tuple[float, str, Point, float]] = []
    for rank, place in enumerate(usual):
        if place in h.openable and not will_pick_up(inp, target):
            continue
        for where, distance in instances_on_map(inp.semantic_map, place, pose.x, pose.y)[: p.usual_instances]:
            if any(math.dist(where, done) < p.checked_match_m for done in m.checked) or distance < p.usual_place_min_m:
                continue
            options.append((distance + p.usual_rank_penalty_m * rank, place, where, distance))
    if not options or ctx.subgoal.prior_trips >= p.max_prior_trips:
        return None
    _, place, where, distance = min(options)
    ctx.subgoal.prior_trips += 1
    ctx.think(
        f"{target}s are usually on or in a {place}; the map shows one {distance:.1f} m "
        f"{direction_words(bearing_to(inp, where))} of me that I have not checked."
    )
    if nearest_is(ctx, place, where) and may_navigate(ctx, place):
        ctx.think(f"I walk to that {place} to look.")
        return Decision("navigate", target=place)
    m.checked.append(where)  # one visit by marker is enough
    return go_to(ctx, place, where, distance)


def search_containers(ctx: Context, target: str) -> Decision | None:
    """Open the nearest unsearched container that may hide ``target`` (None: none left)."""
    inp, p, m, s = ctx.inp, ctx.params, ctx.episode, ctx.subgoal
    pose = inp.observation.pose
    options: list[tuple[float, str, Point]] = []
    for rank, category in enumerate(ctx.vocabulary.containers_for(target)):
        places: list[tuple[Point, float]] = []
        if inp.semantic_map is not None and inp.rendered_map is not None:
            places = instances_on_map(inp.semantic_map, category, pose.x, pose.y)
        if inp.segmentation is not None:
            seen = sight(inp.observation, inp.segmentation, category, p.min_target_pixels)
            if seen is not None and seen.world is not None and seen.pixels >= p.min_target_pixels:
                places.append((seen.world, seen.distance_m))
        usual = rank < len(ctx.vocabulary.usual_places.get(target, ()))
        for where, distance in places:
            if any(math.dist(where, done) < p.searched_match_m for done in m.searched):
                continue
            options.append((distance + (0.0 if usual else p.unusual_container_penalty_m), category, where))
    if not options:
        return None
    _, category, where = min(options)
    seen = sight(inp.observation, inp.segmentation, category, p.min_target_pixels) if inp.segmentation else None
    here = seen is not None and seen.world is not None and math.dist(seen.world, where) < p.sighting_match_m
    if here and seen is not None and seen.range_m <= p.reach_m:
        level = level_camera(ctx)
        if level is not None:
            return level
        m.inside_looks = 0
        m.searched.append(where)
        m.opened = (category, where, target)
        ctx.think(f"The {target} may be inside the {category} in front of me; I open it to look.")
        return Decision("interaction", action=Interaction.OPEN.value, target=category, target_pixel=seen.pixel)
    distance = math.hypot(where[0] - pose.x, where[1] - pose.y)
    bearing = bearing_to(inp, where)
    ctx.think(
        f"I explored without finding the {target}; it may be inside a closed {category}, "
        f"{distance:.1f} m {direction_words(bearing)} of me."
    )
    if distance <= p.reach_m + p.near_margin_m and not here:
        s.near_tries += 1
        if s.near_tries > p.max_container_view_tries:  # cannot get a view of it: skip this one
            m.searched.append(where)
            s.near_tries = 0
            ctx.think(f"I cannot get that {category} into view; I skip it.")
            return rotate_left()
        if abs(bearing) > p.face_tolerance_deg:
            ctx.think("It is right next to me; I turn to face it.")
            return turn_towards(bearing)
        tilt = look(ctx, down=True)
        if tilt is not None:
            ctx.think("It should be in front of me; I look down at it.")
            return tilt
        s.near_tries = p.untiltable_near_tries  # cannot tilt further: skip it next time
    if seen is not None and seen.world is not None and here:
        choice = marker_towards(ctx, seen.world, seen.distance_m)
        if choice is not None:
            ctx.think(f"Marker {choice[0]} is next to it ({choice[1]:.1f} m away).")
            return Decision("marker", marker_id=choice[0])
    if nearest_is(ctx, category, where) and may_navigate(ctx, category):
        ctx.think(f"I walk to that {category}.")
        return Decision("navigate", target=category)
    return go_to(ctx, category, where, distance)


def close_after_search(ctx: Context, subgoal: Subgoal, target: str, seen: Sighting | None) -> Decision | None:
    """Close a container opened while searching once it is no longer needed open."""
    inp, p, m = ctx.inp, ctx.params, ctx.episode
    if m.opened is None:
        return None
    category, where, looked_for = m.opened
    still_looking = subgoal.action in ("navigate", "pickup") and target == looked_for
    if still_looking and seen is not None:
        return None  # found it inside: take it first
    if still_looking and m.inside_looks < p.max_inside_looks:
        # look inside from the walking pitch: down first, then up
        start = m.initial_pitch if m.initial_pitch is not None else p.default_walking_pitch_deg
        down = m.inside_looks == 0
        m.inside_looks += 1
        tilt = look(ctx, down=down and inp.observation.camera_pitch_deg <= start)
        if tilt is not None:
            ctx.think(f"The {looked_for} is not in sight yet; I tilt the camera to look into the {category}.")
            return tilt
    m.opened = None
    if inp.segmentation is None:
        return None
    box = sight(inp.observation, inp.segmentation, category, p.min_target_pixels)
    if box is None or box.world is None or box.range_m > p.reach_m or math.dist(box.world, where) > p.sighting_match_m:
        return None
    why = f"the {looked_for} was not inside" if still_looking else "I have what I needed from it"
    ctx.think(f"I close the {category} I opened ({why}).")
    return Decision("interaction", action=Interaction.CLOSE.value, target=category, target_pixel=box.pixel)
