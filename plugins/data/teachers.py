"""The ``template`` teacher: a weight-free chain of thought written from the ground truth.

It says what the view shows, where the subgoal's target is relative to the agent and on the
map, and why the label's choice follows — but only what the planner itself could know: a target
that is neither in the view nor labelled on the map is called unseen, never located (a chain of
thought that knows the unseen would teach hallucination). Every claim is one sentence with one
object, so the rule judge can check it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel

from step_framework.stages import BuildContext
from step_framework.types import Decision, RenderedMap, SceneObject
from step_plugins.vlm.prompts import describe_subgoal, format_decision

from .components import TeacherText
from .keyframe import Keyframe, bearing_deg, floor_distance, sector

#: How the text names each sector relative to the agent.
SECTOR_PHRASES: dict[str, str] = {
    "front": "straight ahead of me",
    "front-right": "to my front-right",
    "right": "to my right",
    "back-right": "to my back-right",
    "back": "behind me",
    "back-left": "to my back-left",
    "left": "to my left",
    "front-left": "to my front-left",
}
#: How the text names a direction on the map image.
MAP_PHRASES: dict[str, str] = {
    "up": "above", "up-right": "up and to the right of", "right": "to the right of",
    "down-right": "down and to the right of", "down": "below", "down-left": "down and to the left of",
    "left": "to the left of", "up-left": "up and to the left of",
}
#: How the text says each interaction ("so I ... it now").
DOING: dict[str, str] = {
    "pickup": "pick it up", "put": "put it there", "open": "open it", "close": "close it",
    "toggle_on": "turn it on", "toggle_off": "turn it off", "slice": "slice it",
}
MAX_LISTED = 5


def _join(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def target_of(keyframe: Keyframe) -> str | None:
    """The object the current subgoal is about (:attr:`~step_framework.types.Subgoal.aimed_at`)."""
    return None if keyframe.subgoal is None else keyframe.subgoal.aimed_at


def map_direction(rendered: RenderedMap, here: tuple[float, float], there: tuple[float, float]) -> str | None:
    """Where ``there`` lies from ``here`` on the map image (``up``, ``down-left``, ...)."""
    affine = np.asarray(rendered.world_to_pixel, dtype=float)
    (u0, v0), (u1, v1) = (affine[:2, :2] @ np.array(p) + affine[:2, 2] for p in (here, there))
    du, dv = u1 - u0, v1 - v0
    if math.hypot(du, dv) < 3.0:
        return None
    angle = math.degrees(math.atan2(du, -dv)) % 360.0  # 0 = up on the image, clockwise
    return ("up", "up-right", "right", "down-right", "down", "down-left", "left", "up-left")[int((angle + 22.5) // 45) % 8]


@dataclass(frozen=True)
class ThoughtFacts:
    """What a thought states about the subgoal's object, from the ground truth at a keyframe.

    ``known`` is whether the planner could know where the object is (it is in the view or
    labelled on the map); ``sector`` and ``distance_m`` are only set when it is known."""

    target: str | None
    in_view: bool
    on_map: bool
    sector: str | None = None
    distance_m: float | None = None
    map_direction: str | None = None

    @property
    def known(self) -> bool:
        return self.sector is not None

    def to_dict(self) -> dict[str, Any]:
        return {"target": self.target, "in_view": self.in_view, "on_map": self.on_map, "known": self.known,
                "sector": self.sector, "distance_m": None if self.distance_m is None else round(self.distance_m, 3),
                "map_direction": self.map_direction}


def thought_facts(k: Keyframe) -> tuple[ThoughtFacts, SceneObject | None]:
    """The facts a thought states at ``k``, and the nearest instance of the target if known."""
    truth, pose = k.truth, k.truth.pose
    target = target_of(k)
    obj = truth.nearest(target) if target else None
    in_view = bool(target and target in truth.visible.values())
    on_map = bool(target and k.rendered_map and any(l.category == target for l in k.rendered_map.labels))
    if obj is None or not (in_view or on_map):
        return ThoughtFacts(target, in_view, on_map), None
    direction = map_direction(k.rendered_map, (pose.x, pose.y), obj.center[:2]) if on_map and k.rendered_map else None
    return ThoughtFacts(target, in_view, on_map, sector(bearing_deg(pose, *obj.center[:2])),
                        floor_distance(pose, obj), direction), obj


class TemplateTeacher:
    """Writes ``Thought: ...`` / ``Decision: ...`` from templates and the ground truth."""

    def write(self, keyframe: Keyframe, label: Decision, prompt: Any) -> TeacherText:
        answer = format_decision(label, keyframe.truth.held)
        if not prompt.meta.get("cot", True):
            return TeacherText(f"Decision: {answer}")
        thought = " ".join(s for s in self._thought(keyframe, label) if s)
        return TeacherText(f"Thought: {thought}\nDecision: {answer}")

    def _thought(self, k: Keyframe, label: Decision) -> list[str]:
        truth = k.truth
        structural = set(k.vocabulary.structural)
        visible = sorted(
            {c for c in truth.visible.values() if c not in structural},
            key=lambda c: (self._distance(k, c), c),
        )[:MAX_LISTED]
        lines = [f"My subgoal is: {describe_subgoal(k.subgoal).rstrip('.')}." if k.subgoal else ""]
        if truth.held:
            lines.append(f"I am holding the {truth.held}.")
        lines.append(f"In the view I see {_join(visible)}." if visible else "The view shows no objects, only the room itself.")
        facts, obj = thought_facts(k)
        target = facts.target
        if facts.known and obj is not None:
            lines.append(f"The {target} is {SECTOR_PHRASES[facts.sector]}, about {facts.distance_m:.1f} m away.")
            if facts.map_direction:
                lines.append(f"On the map it lies {MAP_PHRASES[facts.map_direction]} the red arrow that marks me.")
        elif target:
            lines.append(f"I have not found the {target} yet: it is neither in the view nor on the map.")
        lines.append(self._because(k, label, target, obj, facts.sector))
        return lines

    @staticmethod
    def _distance(k: Keyframe, category: str) -> float:
        obj = k.truth.nearest(category)
        return floor_distance(k.truth.pose, obj) if obj else math.inf

    def _because(self, k: Keyframe, label: Decision, target: str | None, obj: SceneObject | None, where: str | None) -> str:
        pose = k.truth.pose
        if label.kind == "marker":
            marker = k.planner_input.markers[int(label.marker_id)]  # type: ignore[arg-type]
            mx, my = marker.world[0], marker.world[1]
            side = SECTOR_PHRASES[sector(bearing_deg(pose, mx, my))]
            reach = f"Marker {label.marker_id} is {side}, {math.hypot(mx - pose.x, my - pose.y):.1f} m away"
            if obj is not None:
                closer = math.hypot(obj.center[0] - mx, obj.center[1] - my) < math.hypot(obj.center[0] - pose.x, obj.center[1] - pose.y)
                return reach + (", on the way there, so I walk to it." if closer else ", around the obstacles in my way, so I walk to it.")
            return reach + ", on open floor that leads further into the rooms, so I walk to it to search."
        if label.kind == "base_action":
            action = str(label.action)
            if action == "MoveAhead":
                return "The floor right ahead is free, so I step forward."
            if action in ("LookDown", "LookUp"):
                tilt = "down" if action == "LookDown" else "up"
                return f"What I need is {'below' if tilt == 'down' else 'above'} the middle of my view, so I look {tilt}."
            turn = "left" if action == "RotateLeft" else "right"
            if obj is not None:
                return f"No marker leads the way I need, so I turn {turn} to face my goal."
            return f"No marker leads anywhere new, so I turn {turn} to look around."
        if label.kind == "interaction":
            doing = DOING[format_decision(label, k.truth.held).split(" ")[0]]
            return f"It is in view and within reach, so I {doing} now." if obj is not None else f"I {doing} from here."
        if label.kind == "stop":
            return "I have arrived: what the subgoal asks for is right here, so this subgoal is done."
        if label.kind == "navigate":
            if target and obj is None:
                return f"The map shows a {label.target}, where a {target} may be, so I walk there to look."
            return f"The map shows the {label.target}, so I walk there."
        return ""


def build_template(params: BaseModel, context: BuildContext) -> TemplateTeacher:
    """Factory of the ``template`` teacher."""
    return TemplateTeacher()
