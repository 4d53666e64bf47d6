"""The `heuristic` planner: a weight-free spatial reasoner that thinks out loud.

It reads what a model would read — the subgoal, the segmented view with its depth, the
numbered markers, the Annotated Semantic Map (its labels) and the semantic map behind it —
and writes a short chain of thought (what is visible, where the target is relative to the
agent, which marker leads there and why) before one decision:

* the target is visible and in reach -> the subgoal's interaction (or ``stop`` for navigate);
* visible but far -> the marker nearest to it (at a stand-off), else ``navigate`` to it;
* on the map but not in view -> ``navigate`` to its cells, or turn to face it when close;
* unknown -> look around once, then the marker that leads to the most unexplored space.

Without markers it falls back to base actions; without a rendered map it ignores what the
map knows about targets (the planner did not "see" the map). State kept per episode: scan
rotations, failures per subgoal, markers already walked to, targets reported unreachable.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from step_framework.stages import BuildContext, StageBase
from step_framework.types import (
    SUBGOAL_INTERACTIONS,
    BaseAction,
    Decision,
    EpisodeSpec,
    Interaction,
    PlannerInput,
    Subgoal,
)

from .affordances import OPENABLE, PICKUPABLE, USUAL_PLACES, containers_to_search
from .params import HeuristicParams
from .scene import (
    STRUCTURE,
    MapTarget,
    Sighting,
    direction_words,
    frontier_cells,
    instances_on_map,
    locate_on_map,
    marker_xy,
    relative_bearing,
    sight,
    unexplored_near,
    visible_categories,
)

#: Subgoal action -> the interaction that completes it (the core's table).
INTERACTIONS: dict[str, str] = SUBGOAL_INTERACTIONS
FACE_TOLERANCE_DEG = 40.0
NO_SUBGOAL_EXPLORE = 6


@dataclass
class _Memory:
    subgoal_key: tuple | None = None
    subgoal_decisions: int = 0
    failures: int = 0
    looked: int = 0  # LookUp/LookDown taken for this subgoal (net, down positive)
    turns_to_face: int = 0
    scans: int = 0
    unreachable: dict[str, int] = field(default_factory=dict)
    walked: list[tuple[float, float]] = field(default_factory=list)
    decisions_without_subgoal: int = 0
    explores: int = 0  # exploration decisions for this subgoal
    already: bool = False  # the environment said the subgoal's state already holds
    searched: list[tuple[float, float]] = field(default_factory=list)  # containers looked into
    tilts: int = 0  # camera tilts to retry an interaction, this subgoal
    near_tries: int = 0  # decisions spent next to a mapped target that stays out of view
    blocked: list[tuple[float, float]] = field(default_factory=list)  # marker points found unreachable
    avoid: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # per category: places to skip
    placed: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # where it put objects down
    last_marker: tuple[float, float] | None = None
    last_put: tuple[str, tuple[float, float]] | None = None  # (object, where) of the last PutObject
    last_target_world: tuple[float, float] | None = None  # where the last interaction's target was
    last_step: int = -1  # low-level step count at the previous decision
    initial_pitch: float | None = None  # camera pitch at the episode's start (the walking pitch)
    arrived: str | None = None  # category the local planner last brought the agent to
    checked: list[tuple[float, float]] = field(default_factory=list)  # usual places already looked at
    inside_looks: int = 0  # camera tilts to look into the container just opened
    prior_trips: int = 0  # trips to usual places for the current subgoal
    opened: tuple[str, tuple[float, float], str] | None = None  # (container, where, looked for)


def target_of(subgoal: Subgoal) -> str | None:
    """The category a subgoal's last step acts on (the receptacle for put)."""
    return subgoal.receptacle if subgoal.action == "put" else subgoal.target


class HeuristicPlanner(StageBase):
    """Rule-based point-level planner with an explicit, input-derived chain of thought."""

    def __init__(self, params: HeuristicParams) -> None:
        self.params = params
        self.memory = _Memory()

    def reset(self, episode: EpisodeSpec) -> None:
        self.memory = _Memory()

    # -- entry point -------------------------------------------------------------------------

    def decide(self, planner_input: PlannerInput) -> Decision:
        started = time.perf_counter()
        thoughts: list[str] = []
        decision = self._decide(planner_input, thoughts)
        decision.reasoning = " ".join(thoughts)
        decision.raw_text = f"Reasoning: {decision.reasoning}\nDecision: {decision.describe()}"
        decision.latency_ms = (time.perf_counter() - started) * 1000.0
        m = self.memory
        m.last_step = planner_input.step
        m.last_marker = None
        if decision.kind == "marker" and decision.marker_id in planner_input.markers:
            m.last_marker = marker_xy(planner_input.markers[decision.marker_id])
            m.walked.append(m.last_marker)
        return decision

    def _decide(self, inp: PlannerInput, thoughts: list[str]) -> Decision:
        m = self.memory
        if m.initial_pitch is None:
            m.initial_pitch = inp.observation.camera_pitch_deg
        seg = inp.segmentation
        if seg is not None:
            seen = [c for c in visible_categories(seg) if c not in STRUCTURE][:6]
            thoughts.append(f"I see {', '.join(seen)}." if seen else "I see no objects, only floor and walls.")
        if inp.feedback:
            thoughts.append(f"Last decision feedback: {inp.feedback}.")
        subgoal = inp.subgoal
        if subgoal is None:
            return self._without_subgoal(inp, thoughts)
        key = (inp.subgoal_index, subgoal)
        if key != m.subgoal_key:
            m.subgoal_key, m.subgoal_decisions, m.failures, m.looked, m.turns_to_face = key, 0, 0, 0, 0
            m.explores, m.already, m.tilts, m.near_tries, m.prior_trips = 0, False, 0, 0, 0
            m.unreachable = {}  # the map has grown since: give every place another chance
        m.subgoal_decisions += 1
        target = target_of(subgoal)
        held = inp.observation.held_object
        if subgoal.action == "put" and subgoal.target and held is None:
            # Nothing in hand (the pickup was skipped or failed): fetch the object first.
            thoughts.append(f"I am not holding the {subgoal.target}; I must pick it up before I can put it.")
            subgoal = Subgoal("pickup", subgoal.target, None, subgoal.text)
            target = subgoal.target
        elif subgoal.action == "put" and target is None and seg is not None:
            target = self._surface_in_view(inp, subgoal.target)
            if target is not None:
                thoughts.append(f"The subgoal says put the {subgoal.target} down; the {target} in front of me will do.")
            else:
                look = self._look(inp, down=True) if m.looked < 2 else None
                m.looked += int(look is not None)
                thoughts.append(f"I must put the {subgoal.target} down but see no surface in reach; I "
                                + ("look down." if look else "turn."))
                return look or Decision("base_action", action=BaseAction.ROTATE_LEFT.value)
        thoughts.append(f"Subgoal {inp.subgoal_index + 1}/{len(inp.subgoals)}: {subgoal.action} {target}.")
        if target is None:
            thoughts.append("The subgoal names no target, so I consider it done.")
            return Decision("stop")
        self._note_feedback(inp, target)

        if m.already:
            thoughts.append(f"The environment says the {target} already is as the subgoal wants; moving on.")
            return Decision("stop")

        avoid = self._avoid(inp, subgoal, target)
        seen = sight(inp.observation, seg, target, self.params.min_target_pixels, avoid) if seg is not None else None
        if seen is not None and seen.pixels < self.params.min_target_pixels:
            seen = None
        in_reach = seen is not None and seen.range_m <= self.params.reach_m
        if m.subgoal_decisions > self.params.max_subgoal_decisions and not in_reach:
            thoughts.append(f"I spent {m.subgoal_decisions - 1} decisions on it without success; moving on.")
            return Decision("stop")
        mapped = self._mapped(inp, target, avoid)
        thoughts.append(self._where(target, seen, mapped))
        if avoid:
            thoughts.append(f"I skip the {target} at {len(avoid)} place(s) I already dealt with.")
        tidy = self._close_after_search(inp, subgoal, target, seen, thoughts)
        if tidy is not None:
            return tidy

        if subgoal.action == "navigate":
            if seen is not None and seen.distance_m <= self.params.navigate_done_m:
                thoughts.append(f"It is within {self.params.navigate_done_m:.1f} m and in view, so I am there.")
                return Decision("stop")
        elif seen is not None and seen.range_m <= self.params.reach_m:
            return self._interact(inp, subgoal, target, seen, thoughts)
        return self._approach(inp, target, seen, mapped, thoughts)

    def _surface_in_view(self, inp: PlannerInput, held: str | None) -> str | None:
        """The largest visible non-structure category in reach other than the held object."""
        assert inp.segmentation is not None
        for category, pixels in visible_categories(inp.segmentation).items():
            if category in STRUCTURE or category == held or pixels < self.params.min_target_pixels:
                continue
            seen = sight(inp.observation, inp.segmentation, category, self.params.min_target_pixels)
            if seen is not None and seen.range_m <= self.params.reach_m:
                return category
        return None

    # -- feedback and knowledge --------------------------------------------------------------

    def _note_feedback(self, inp: PlannerInput, target: str) -> None:
        m = self.memory
        if not inp.history:
            return
        last = inp.history[-1]
        if last.kind == "navigate":
            m.arrived = last.target if not inp.feedback else None
        elif last.kind == "marker":
            m.arrived = None
        if m.last_put is not None and last.kind == "interaction" and last.action == Interaction.PUT.value:
            if not inp.feedback:  # it stands there now: fetching "another one" must not take it back
                obj, where = m.last_put
                placed = sight(inp.observation, inp.segmentation, obj) if inp.segmentation is not None else None
                if placed is not None and placed.world is not None and math.dist(placed.world, where) < 1.5:
                    where = placed.world
                m.placed.setdefault(obj, []).append(where)
            m.last_put = None
        if not inp.feedback:
            return
        if last.kind == "interaction" and "already" in inp.feedback:
            m.already = last.completes_subgoal
        elif last.kind == "interaction":
            m.failures += 1
            if "no room" in inp.feedback and last.target and m.last_target_world is not None:
                m.avoid.setdefault(last.target, []).append(m.last_target_world)  # try another one
        elif last.kind == "navigate" and last.target:
            m.unreachable[last.target] = m.unreachable.get(last.target, 0) + 1
        elif last.kind == "marker" and m.last_marker is not None:
            m.blocked.append(m.last_marker)

    def _avoid(self, inp: PlannerInput, subgoal: Subgoal | None, target: str) -> list[tuple[float, float]]:
        """Places of ``target`` to skip: ones that proved useless, and — when fetching another one
        (navigate X, pickup X after X was put somewhere) — the ones it put down itself."""
        m = self.memory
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

    def _mapped(self, inp: PlannerInput, target: str, avoid: list[tuple[float, float]]) -> MapTarget | None:
        """The target on the map — only when the planner was shown the map."""
        if inp.semantic_map is None or inp.rendered_map is None:
            return None
        return locate_on_map(inp.semantic_map, inp.rendered_map, target, inp.observation, avoid)

    @staticmethod
    def _where(target: str, seen: Sighting | None, mapped: MapTarget | None) -> str:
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

    # -- decisions -----------------------------------------------------------------------------

    def _interact(self, inp: PlannerInput, subgoal: Subgoal, target: str, seen: Sighting, thoughts: list[str]) -> Decision:
        p = self.params
        m = self.memory
        action = INTERACTIONS.get(subgoal.action)
        if action is None:
            thoughts.append(f"I do not know how to '{subgoal.action}'; skipping it.")
            return Decision("stop")
        if m.failures > p.max_interaction_retries:
            thoughts.append(f"{action} on {target} failed {m.failures} times; I give this subgoal up.")
            return Decision("stop")
        if "is closed" in inp.feedback and target in OPENABLE and action == Interaction.PUT.value:
            thoughts.append(f"The {target} is closed; I open it first.")
            return Decision("interaction", action=Interaction.OPEN.value, target=target, target_pixel=seen.pixel)
        if m.failures and m.failures % 2 == 1 and m.tilts < 2 and "not visible" in inp.feedback:
            # Retry from a better view: tilt towards the target's row in the image.
            tilt = self._look(inp, down=seen.pixel[1] > inp.observation.height / 2)
            m.tilts += 1
            if tilt is not None:
                thoughts.append(f"The last {action} failed; I tilt the camera ({tilt.action}) to see {target} better.")
                return tilt
        thoughts.append(f"{target} is within reach ({seen.range_m:.1f} m from the camera), so I {action} it.")
        m.last_target_world = seen.world
        if action == Interaction.PUT.value and subgoal.target and seen.world is not None:
            m.last_put = (subgoal.target, seen.world)
        completes = inp.subgoal is not None and INTERACTIONS.get(inp.subgoal.action) == action
        return Decision("interaction", action=action, target=target, target_pixel=seen.pixel, completes_subgoal=completes)

    def _approach(
        self, inp: PlannerInput, target: str, seen: Sighting | None, mapped: MapTarget | None, thoughts: list[str]
    ) -> Decision:
        p = self.params
        m = self.memory
        if inp.prompted_view is None:
            return self._approach_blind(inp, target, seen, thoughts)
        if seen is not None and seen.world is not None:
            choice = self._marker_towards(inp, seen.world, seen.distance_m)
            if choice is not None:
                marker_id, gap = choice
                thoughts.append(
                    f"Marker {marker_id} is the marker closest to the {target} at a safe stand-off "
                    f"({gap:.1f} m from it), so walking there brings it within reach."
                )
                return Decision("marker", marker_id=marker_id)
            idle = bool(inp.history) and inp.history[-1].kind == "navigate" and inp.history[-1].target == target \
                and m.last_step == inp.step
            if inp.semantic_map is not None and m.unreachable.get(target, 0) < 2 and not idle:
                thoughts.append(f"No marker gets me closer; I walk to the {target} on the map.")
                return Decision("navigate", target=target)
            if abs(seen.bearing_deg) > FACE_TOLERANCE_DEG / 2:
                turn = BaseAction.ROTATE_LEFT if seen.bearing_deg > 0 else BaseAction.ROTATE_RIGHT
                thoughts.append(f"Walking there did not bring me closer; I turn {direction_words(seen.bearing_deg)} to face it.")
                return Decision("base_action", action=turn.value)
            thoughts.append("It is straight ahead, just out of reach; I step forward.")
            return Decision("base_action", action=BaseAction.MOVE_AHEAD.value)
        if mapped is not None:
            # Close on the map and brought here by the local planner (not through a wall).
            near = mapped.distance_m <= max(p.navigate_done_m, p.reach_m) + 0.3 and m.arrived == target
            if not near and m.unreachable.get(target, 0) >= 2:
                thoughts.append(f"The local planner finds no path to the {target} on the map; I head towards it.")
                m.unreachable[target] = 0 if m.near_tries > 6 else m.unreachable[target]
                m.near_tries += 1
                return self._go_to(inp, target, mapped.world, mapped.distance_m, thoughts)
            if near:
                m.near_tries += 1
                if abs(mapped.bearing_deg) > FACE_TOLERANCE_DEG and m.turns_to_face < 3:
                    m.turns_to_face += 1
                    turn = BaseAction.ROTATE_LEFT if mapped.bearing_deg > 0 else BaseAction.ROTATE_RIGHT
                    thoughts.append(f"It is close but {direction_words(mapped.bearing_deg)}; I turn to face it.")
                    return Decision("base_action", action=turn.value)
                if seen is None and m.looked < 2:
                    m.looked += 1
                    look = self._look(inp, down=True)
                    if look is not None:
                        thoughts.append("It should be right in front of me but is not in view; I look down.")
                        return look
                if seen is None and m.looked < 4:
                    m.looked += 1
                    look = self._look(inp, down=False)
                    if look is not None:
                        thoughts.append("Looking down did not show it; I look up.")
                        return look
                choice = self._marker_towards(inp, mapped.world, mapped.distance_m + 0.6)
                if choice is not None and m.near_tries <= 8:
                    thoughts.append(f"I try it from marker {choice[0]}, {choice[1]:.1f} m from where the map has it.")
                    return Decision("marker", marker_id=choice[0])
                m.near_tries, m.looked, m.turns_to_face = 0, 0, 0
                if target in PICKUPABLE:
                    thoughts.append(f"The {target} the map shows here stays out of view; I look for another one.")
                    m.avoid.setdefault(target, []).append(mapped.world)
                else:
                    thoughts.append(f"I cannot get the {target} into view from here; I move elsewhere.")
                    m.unreachable[target] = 0
                return self._explore(inp, thoughts)
            if m.unreachable.get(target, 0) < 2:
                if self._avoid(inp, inp.subgoal, target) and not self._nearest_is(inp, target, mapped.world):
                    return self._go_to(inp, target, mapped.world, mapped.distance_m, thoughts)
                thoughts.append(f"I walk to the {target} on the map; the local planner finds the path.")
                return Decision("navigate", target=target)
            thoughts.append(f"The way to the {target} is blocked on the map; I explore instead.")
        elif seen is None and m.scans >= p.max_scan_rotations:
            prior = self._where_it_usually_is(inp, target, thoughts)
            if prior is not None:
                return prior
            if (
                target in PICKUPABLE
                and self._will_pick_up(inp, target)
                and m.explores >= p.search_after_explores
            ):
                search = self._search(inp, target, thoughts)
                if search is not None:
                    return search
        return self._explore(inp, thoughts)

    @staticmethod
    def _will_pick_up(inp: PlannerInput, target: str) -> bool:
        """Whether a remaining subgoal picks ``target`` up (an ObjectNav target is never hidden)."""
        return any(s.action == "pickup" and s.target == target for s in inp.subgoals[inp.subgoal_index :]) or (
            inp.subgoal is not None and inp.subgoal.action == "pickup"
        )

    def _where_it_usually_is(self, inp: PlannerInput, target: str, thoughts: list[str]) -> Decision | None:
        """Go and look at the nearest mapped place where ``target`` usually is, not yet checked."""
        m = self.memory
        if inp.semantic_map is None or inp.rendered_map is None:
            return None
        pose = inp.observation.pose
        if inp.history and inp.history[-1].kind == "navigate" and inp.history[-1].target in USUAL_PLACES.get(target, ()):
            # just went to look at one: it did not show the target
            here = instances_on_map(inp.semantic_map, inp.history[-1].target, pose.x, pose.y)
            if here and here[0][1] < 2.0:
                m.checked.append(here[0][0])
        options: list[tuple[float, str, tuple[float, float], float]] = []
        for rank, place in enumerate(USUAL_PLACES.get(target, ())):
            if place in OPENABLE and not self._will_pick_up(inp, target):
                continue
            for where, distance in instances_on_map(inp.semantic_map, place, pose.x, pose.y)[:3]:
                if any(math.dist(where, done) < 1.0 for done in m.checked) or distance < 1.0:
                    continue
                options.append((distance + 1.5 * rank, place, where, distance))
        if not options or m.prior_trips >= self.params.max_prior_trips:
            return None
        _, place, where, distance = min(options)
        m.prior_trips += 1
        thoughts.append(
            f"{target}s are usually on or in a {place}; the map shows one {distance:.1f} m "
            f"{direction_words(self._bearing(inp, where))} of me that I have not checked."
        )
        if self._nearest_is(inp, place, where) and m.unreachable.get(place, 0) < 2:
            thoughts.append(f"I walk to that {place} to look.")
            return Decision("navigate", target=place)
        m.checked.append(where)  # one visit by marker is enough
        return self._go_to(inp, place, where, distance, thoughts)

    def _nearest_is(self, inp: PlannerInput, category: str, where: tuple[float, float]) -> bool:
        """Whether the map's nearest region of ``category`` is the one at ``where``."""
        if inp.semantic_map is None:
            return False
        pose = inp.observation.pose
        nearest = instances_on_map(inp.semantic_map, category, pose.x, pose.y)
        if not nearest:
            return False
        region = np.asarray(nearest[0][0])
        others = instances_on_map(inp.semantic_map, category, where[0], where[1])
        return bool(others) and float(np.linalg.norm(np.asarray(others[0][0]) - region)) < 0.6

    def _go_to(
        self, inp: PlannerInput, category: str, where: tuple[float, float], distance: float, thoughts: list[str]
    ) -> Decision:
        """Head for one particular place: a marker towards it, else turn towards it."""
        choice = self._marker_towards(inp, where, distance)
        if choice is not None:
            thoughts.append(f"Marker {choice[0]} leads towards that {category} ({choice[1]:.1f} m from it).")
            return Decision("marker", marker_id=choice[0])
        bearing = self._bearing(inp, where)
        turn = BaseAction.ROTATE_LEFT if bearing > 0 else BaseAction.ROTATE_RIGHT
        thoughts.append(f"No marker leads there; I turn {direction_words(bearing)} towards it.")
        return Decision("base_action", action=turn.value)

    # -- looking inside closed containers ----------------------------------------------------

    def _search(self, inp: PlannerInput, target: str, thoughts: list[str]) -> Decision | None:
        """Open the nearest unsearched container that may hide ``target`` (None: none left)."""
        p = self.params
        m = self.memory
        pose = inp.observation.pose
        options: list[tuple[float, str, tuple[float, float]]] = []
        for rank, category in enumerate(containers_to_search(target)):
            places: list[tuple[tuple[float, float], float]] = []
            if inp.semantic_map is not None and inp.rendered_map is not None:
                places = instances_on_map(inp.semantic_map, category, pose.x, pose.y)
            if inp.segmentation is not None:
                seen = sight(inp.observation, inp.segmentation, category, p.min_target_pixels)
                if seen is not None and seen.world is not None and seen.pixels >= p.min_target_pixels:
                    places.append((seen.world, seen.distance_m))
            usual = rank < len(USUAL_PLACES.get(target, ()))
            for where, distance in places:
                if any(math.dist(where, done) < 0.6 for done in m.searched):
                    continue
                options.append((distance + (0.0 if usual else 2.0), category, where))
        if not options:
            return None
        _, category, where = min(options)
        seen = sight(inp.observation, inp.segmentation, category, p.min_target_pixels) if inp.segmentation else None
        here = seen is not None and seen.world is not None and math.dist(seen.world, where) < 1.0
        if here and seen is not None and seen.range_m <= p.reach_m:
            level = self._level_camera(inp, thoughts)
            if level is not None:
                return level
            m.inside_looks = 0
            m.searched.append(where)
            m.opened = (category, where, target)
            thoughts.append(f"The {target} may be inside the {category} in front of me; I open it to look.")
            return Decision("interaction", action=Interaction.OPEN.value, target=category, target_pixel=seen.pixel)
        distance = math.hypot(where[0] - pose.x, where[1] - pose.y)
        bearing = self._bearing(inp, where)
        thoughts.append(
            f"I explored without finding the {target}; it may be inside a closed {category}, "
            f"{distance:.1f} m {direction_words(bearing)} of me."
        )
        if distance <= p.reach_m + 0.3 and not here:
            m.near_tries += 1
            if m.near_tries > 4:  # cannot get a view of it: skip this one
                m.searched.append(where)
                m.near_tries = 0
                thoughts.append(f"I cannot get that {category} into view; I skip it.")
                return Decision("base_action", action=BaseAction.ROTATE_LEFT.value)
            if abs(bearing) > FACE_TOLERANCE_DEG:
                turn = BaseAction.ROTATE_LEFT if bearing > 0 else BaseAction.ROTATE_RIGHT
                thoughts.append("It is right next to me; I turn to face it.")
                return Decision("base_action", action=turn.value)
            look = self._look(inp, down=True)
            if look is not None:
                thoughts.append("It should be in front of me; I look down at it.")
                return look
            m.near_tries = 99  # cannot tilt further: skip it next time
        if seen is not None and seen.world is not None and here:
            choice = self._marker_towards(inp, seen.world, seen.distance_m)
            if choice is not None:
                thoughts.append(f"Marker {choice[0]} is next to it ({choice[1]:.1f} m away).")
                return Decision("marker", marker_id=choice[0])
        if self._nearest_is(inp, category, where) and m.unreachable.get(category, 0) < 2:
            thoughts.append(f"I walk to that {category}.")
            return Decision("navigate", target=category)
        return self._go_to(inp, category, where, distance, thoughts)

    def _close_after_search(
        self, inp: PlannerInput, subgoal: Subgoal, target: str, seen: Sighting | None, thoughts: list[str]
    ) -> Decision | None:
        """Close a container opened while searching once it is no longer needed open."""
        m = self.memory
        if m.opened is None:
            return None
        category, where, looked_for = m.opened
        still_looking = subgoal.action in ("navigate", "pickup") and target == looked_for
        if still_looking and seen is not None:
            return None  # found it inside: take it first
        if still_looking and m.inside_looks < 3:
            # look inside from the walking pitch: down first, then up
            start = m.initial_pitch if m.initial_pitch is not None else 30.0
            down = m.inside_looks == 0
            m.inside_looks += 1
            look = self._look(inp, down=down and inp.observation.camera_pitch_deg <= start)
            if look is not None:
                m.opened = (category, where, looked_for)
                thoughts.append(f"The {looked_for} is not in sight yet; I tilt the camera to look into the {category}.")
                return look
        m.opened = None
        if inp.segmentation is None:
            return None
        box = sight(inp.observation, inp.segmentation, category, self.params.min_target_pixels)
        if box is None or box.world is None or box.range_m > self.params.reach_m or math.dist(box.world, where) > 1.0:
            return None
        why = f"the {looked_for} was not inside" if still_looking else f"I have what I needed from it"
        thoughts.append(f"I close the {category} I opened ({why}).")
        return Decision("interaction", action=Interaction.CLOSE.value, target=category, target_pixel=box.pixel)

    @staticmethod
    def _bearing(inp: PlannerInput, where: tuple[float, float]) -> float:
        pose = inp.observation.pose
        return relative_bearing(pose.x, pose.y, pose.heading_deg, where[0], where[1])

    def _marker_towards(
        self, inp: PlannerInput, goal: tuple[float, float], own_distance: float
    ) -> tuple[int, float] | None:
        """The marker nearest the stand-off distance from ``goal`` that gets the agent closer."""
        best: tuple[float, int, float] | None = None
        for marker_id, marker in inp.markers.items():
            mx, my = marker_xy(marker)
            if self._blocked(mx, my):
                continue
            gap = math.hypot(mx - goal[0], my - goal[1])
            if gap > own_distance - 0.2:
                continue
            score = abs(gap - self.params.marker_standoff_m) + (1.0 if gap < 0.3 else 0.0)
            if best is None or score < best[0]:
                best = (score, marker_id, gap)
        return (best[1], best[2]) if best else None

    def _look(self, inp: PlannerInput, down: bool) -> Decision | None:
        """LookDown/LookUp if the camera can tilt further that way (ALFRED: -30..60 degrees)."""
        pitch = inp.observation.camera_pitch_deg
        p = self.params
        if (down and pitch + 15 > p.max_pitch_deg) or (not down and pitch - 15 < p.min_pitch_deg):
            return None
        return Decision("base_action", action=(BaseAction.LOOK_DOWN if down else BaseAction.LOOK_UP).value)

    def _level_camera(self, inp: PlannerInput, thoughts: list[str]) -> Decision | None:
        """Back to the walking pitch before moving on (markers need the floor in view)."""
        start = self.memory.initial_pitch
        pitch = inp.observation.camera_pitch_deg
        if start is None or abs(pitch - start) < 15:
            return None
        thoughts.append(f"My camera is tilted ({pitch:.0f}° instead of {start:.0f}°); I level it before walking on.")
        return self._look(inp, down=pitch < start)

    def _blocked(self, x: float, y: float) -> bool:
        return any(math.hypot(x - bx, y - by) < 0.3 for bx, by in self.memory.blocked)

    def _explore(self, inp: PlannerInput, thoughts: list[str]) -> Decision:
        p = self.params
        m = self.memory
        level = self._level_camera(inp, thoughts)
        if level is not None:
            return level
        if m.scans < p.max_scan_rotations:
            m.scans += 1
            thoughts.append(f"I look around first (turn {m.scans} of {p.max_scan_rotations}) to map the room.")
            return Decision("base_action", action=BaseAction.ROTATE_LEFT.value)
        if not inp.markers:
            if inp.prompted_view is None and inp.observation.depth.size:
                return self._step_blind(inp, thoughts)
            thoughts.append("No markers are on the floor ahead (facing an obstacle); I turn left.")
            return Decision("base_action", action=BaseAction.ROTATE_LEFT.value)
        m.explores += 1
        sm = inp.semantic_map if inp.rendered_map is not None else None  # only a map the planner was shown
        frontier = frontier_cells(sm) if sm is not None else np.zeros((0, 2))
        pose = inp.observation.pose
        best: tuple[float, int, int, float] | None = None
        for marker_id, marker in inp.markers.items():
            mx, my = marker_xy(marker)
            if self._blocked(mx, my):
                continue
            unknown = unexplored_near(sm, mx, my, p.frontier_radius_m) if sm is not None else 0
            to_frontier = float(np.min(np.hypot(frontier[:, 0] - mx, frontier[:, 1] - my))) if len(frontier) else 0.0
            revisit = sum(1 for wx, wy in m.walked if math.hypot(wx - mx, wy - my) < 0.75)
            reach = math.hypot(mx - pose.x, my - pose.y)
            score = unknown * sm.resolution**2 if sm is not None else 0.0
            score += 0.3 * reach - 0.5 * to_frontier - 2.0 * revisit
            if best is None or score > best[0]:
                best = (score, marker_id, unknown, to_frontier)
        if best is None:
            thoughts.append("Every marker in view led nowhere before; I turn left to look elsewhere.")
            return Decision("base_action", action=BaseAction.ROTATE_LEFT.value)
        _, marker_id, unknown, to_frontier = best
        if unknown:
            why = f"{unknown} unexplored cells lie within {p.frontier_radius_m:.1f} m of it"
        elif len(frontier):
            why = f"it is {to_frontier:.1f} m from the nearest frontier of the explored area"
        else:
            why = "it is the farthest new place on the floor ahead"
        thoughts.append(f"To find the target I explore: marker {marker_id}, because {why}.")
        return Decision("marker", marker_id=marker_id)

    def _approach_blind(
        self, inp: PlannerInput, target: str, seen: Sighting | None, thoughts: list[str]
    ) -> Decision:
        """Without markers: turn towards a visible target and step ahead while the way is clear."""
        if seen is None:
            return self._explore(inp, thoughts)
        if abs(seen.bearing_deg) > FACE_TOLERANCE_DEG:
            turn = BaseAction.ROTATE_LEFT if seen.bearing_deg > 0 else BaseAction.ROTATE_RIGHT
            thoughts.append(f"The {target} is {direction_words(seen.bearing_deg)}; I turn towards it.")
            return Decision("base_action", action=turn.value)
        clear = self._clear_ahead(inp)
        if clear > 0.6:
            thoughts.append(f"The {target} is ahead and the floor is clear for {clear:.1f} m; I move ahead.")
            return Decision("base_action", action=BaseAction.MOVE_AHEAD.value)
        turn = BaseAction.ROTATE_LEFT if seen.bearing_deg >= 0 else BaseAction.ROTATE_RIGHT
        thoughts.append(f"Something blocks the way {clear:.1f} m ahead; I turn ({turn.value}) to go around.")
        return Decision("base_action", action=turn.value)

    @staticmethod
    def _clear_ahead(inp: PlannerInput) -> float:
        """Free floor straight ahead (m): depth of the nearest non-floor pixel in the centre strip."""
        depth = inp.observation.depth
        h, w = depth.shape
        strip = depth[h // 4 :, 2 * w // 5 : 3 * w // 5]
        seg = inp.segmentation
        blocked = strip > 0
        if seg is not None:
            blocked &= ~seg.traversable[h // 4 :, 2 * w // 5 : 3 * w // 5]
        values = strip[blocked]
        if not values.size:
            return 3.0
        pitch = math.radians(inp.observation.camera_pitch_deg)
        return float(np.percentile(values, 5)) * math.cos(pitch)

    def _step_blind(self, inp: PlannerInput, thoughts: list[str]) -> Decision:
        """Exploration without markers: step ahead when the floor ahead is clear, else turn."""
        clear = self._clear_ahead(inp)
        if clear > 1.0:
            thoughts.append(f"The way ahead is clear for {clear:.1f} m; I move ahead.")
            return Decision("base_action", action=BaseAction.MOVE_AHEAD.value)
        thoughts.append(f"Something is {clear:.1f} m ahead; I turn left.")
        return Decision("base_action", action=BaseAction.ROTATE_LEFT.value)

    def _without_subgoal(self, inp: PlannerInput, thoughts: list[str]) -> Decision:
        m = self.memory
        m.decisions_without_subgoal += 1
        if m.decisions_without_subgoal > NO_SUBGOAL_EXPLORE:
            thoughts.append("I have no subgoal to pursue and have looked around; I stop.")
            return Decision("stop")
        thoughts.append("There is no subgoal (no decomposer), so I explore.")
        return self._explore(inp, thoughts)


def build(params: HeuristicParams, context: BuildContext) -> HeuristicPlanner:
    """Factory registered as planner ``heuristic``."""
    return HeuristicPlanner(params)
