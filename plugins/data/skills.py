"""Stream B of STEP-CoT: primitive-skill questions made from keyframes (paper Tab. 1).

One generator per skill, each registered as a ``skill`` component (``factory(params, context)``):

========== ============================================== ================ ===================
skill      question                                       images           answer
========== ============================================== ================ ===================
pose       your heading on the north-up map               ``north_map``    ``90°``
direction  where a labelled entity is, relative to you    ``map``          ``back-left``
semantic   which objects the map labels                   ``map``          ``Fridge, Mug``
topology   what lies in one sector (or at an angle θ)     ``map``          ``Mug`` / ``nothing``
breakdown  the instruction as numbered subgoals           (text only)      ``1. navigate Apple``
========== ============================================== ================ ===================

Conventions (every answer can be recomputed from the scene state and the keyframe's renders):

* **Map heading** (``pose``): degrees in [0, 360) measured on the image, 0° = straight up,
  clockwise positive (90° = facing right). It is read off the north-up render's
  ``world_to_pixel``: the agent's world forward vector mapped into the image, so the answer
  is the red arrow's direction in the picture. On the ``asm`` north-up render (world +y up)
  this is ``(90 - heading) mod 360`` of the agent's world heading (counter-clockwise from +x).
* **Bearing** (``direction``, ``topology``): :func:`~.keyframe.bearing_deg` from the true pose,
  0 ahead, clockwise; its sector is :func:`~.keyframe.sector` (eight sectors of 45°).
* **Which point of an entity**: each map label is matched to the scene instance of its
  category whose floor footprint (the x-y extent of its box) is nearest to the label's world
  point; the label counts only within ``match_m`` of it (a stale or wrong label, e.g. an
  object moved since it was mapped, matches nothing). The entity's point is that instance's
  **box centre** (x, y). The label says *which* instance the picture shows; the box centre says
  where it truly is, independent of label layout and map noise.
* Questions avoid answers the picture cannot settle: entities within ``margin_deg`` of a
  sector edge or nearer than ``min_distance_m`` to the agent, labels that match no instance,
  and the held object's category are never asked about, and a sector they might fall in is
  not asked.

Choices (template, entity, sector) come from a random generator seeded by a stable hash of the
skill, ``params.seed``, the episode's id and seed, the keyframe's step and subgoal index: the same
keyframe always gives the same sample. ``every`` = k asks at the 1st, (k+1)-th, ... keyframe of
an episode, counted in the order the generator first sees them (a keyframe shown twice keeps
its place); ``breakdown`` asks once per episode, at the keyframe of step 0 and subgoal 0.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import random
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from step_framework.stages import BuildContext
from step_framework.types import MapLabel, RenderedMap, SceneObject
from step_plugins.vlm.prompts import describe_subgoal

from .components import SkillSample
from .keyframe import SECTORS, Keyframe, bearing_deg, sector

_PKG = "step_plugins.data.skills"
_CONFIG = ConfigDict(extra="forbid", frozen=True)
SECTOR_WIDTH = 360.0 / len(SECTORS)
NOTHING = "nothing"


# --------------------------------------------------------------------------- params


class _CadenceParams(BaseModel):
    model_config = _CONFIG

    every: int = Field(1, ge=1, description="ask at every k-th keyframe of an episode (1 = at each one)")
    seed: int = Field(0, ge=0, description="mixed into the per-keyframe choice of template, entity and sector")


class _GroundingParams(_CadenceParams):
    match_m: float = Field(
        0.5, ge=0.0, le=5.0,
        description="a map label stands for the instance of its category whose floor footprint is this near "
        "its world point (metres); farther labels are stale and never asked about",
    )
    min_distance_m: float = Field(
        0.3, ge=0.0, le=5.0,
        description="entities whose box centre is nearer to the agent than this have no clear bearing (metres)",
    )
    margin_deg: float = Field(
        5.0, ge=0.0, lt=SECTOR_WIDTH / 2,
        description="entities within this many degrees of a sector edge are too close to call",
    )


class PoseSkillParams(_CadenceParams):
    """Params of the ``pose`` skill: the agent's heading on the north-up map (Pose Estimation)."""

    resolution_deg: float = Field(
        1.0, gt=0.0, le=90.0,
        description="the answer is rounded to a multiple of this (degrees; e.g. the rotation step)",
    )
    with_view: bool = Field(False, description="show the egocentric view before the map (images view, north_map)")


class DirectionSkillParams(_GroundingParams):
    """Params of the ``direction`` skill: the sector of one labelled entity (Relative Direction)."""


class SemanticSkillParams(_CadenceParams):
    """Params of the ``semantic`` skill: the categories the map labels (Semantic Perception)."""


class TopologySkillParams(_GroundingParams):
    """Params of the ``topology`` skill: what lies in one sector around the agent (Topological Reasoning)."""

    p_occupied: float = Field(
        0.8, ge=0.0, le=1.0,
        description="probability of asking about a sector with at least one entity (else one with none), "
        "where both kinds are sure",
    )


class BreakdownSkillParams(BaseModel):
    """Params of the ``breakdown`` skill: the instruction as numbered subgoals (Task Breakdown)."""

    model_config = _CONFIG

    seed: int = Field(0, ge=0, description="mixed into the per-episode choice of question template")


# --------------------------------------------------------------------------- shared pieces


def keyframe_rng(keyframe: Keyframe, skill: str, seed: int) -> random.Random:
    """The generator of a skill's choices at one keyframe (a stable hash, not Python's ``hash``)."""
    episode = keyframe.episode
    text = f"{skill}|{seed}|{episode.episode_id}|{episode.seed}|{keyframe.step}|{keyframe.subgoal_index}"
    return random.Random(int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little"))


class _Cadence:
    """Counts an episode's keyframes in the order they are first shown (one episode at a time)."""

    def __init__(self, every: int) -> None:
        self.every = every
        self._episode: str | None = None
        self._order: dict[str, int] = {}

    def ordinal(self, keyframe: Keyframe) -> int:
        if keyframe.episode.episode_id != self._episode:
            self._episode, self._order = keyframe.episode.episode_id, {}
        return self._order.setdefault(keyframe.key(), len(self._order))

    def due(self, keyframe: Keyframe) -> bool:
        return self.ordinal(keyframe) % self.every == 0


def map_heading_deg(rendered: RenderedMap, world_heading_deg: float) -> float:
    """The direction a world heading is drawn in on ``rendered``: 0 up, clockwise, in [0, 360)."""
    h = math.radians(world_heading_deg)
    du, dv = rendered.world_to_pixel[:2, :2] @ (math.cos(h), math.sin(h))
    return math.degrees(math.atan2(du, -dv)) % 360.0


def _round_to(value: float, step: float) -> float:
    return (round(value / step) * step) % 360.0


def format_deg(value: float) -> str:
    """``90°``, ``22.5°``: degrees as the answers write them."""
    return f"{round(value, 3):g}°"


def _footprint_distance(obj: SceneObject, x: float, y: float) -> float:
    dx = max(obj.lo[0] - x, 0.0, x - obj.hi[0])
    dy = max(obj.lo[1] - y, 0.0, y - obj.hi[1])
    return math.hypot(dx, dy)


@dataclass(frozen=True)
class Entity:
    """A labelled category grounded in the scene: the instance its label marks, at its box centre."""

    category: str
    instance_id: int
    x: float
    y: float
    bearing_deg: float
    distance_m: float

    def record(self) -> dict[str, Any]:
        return {"category": self.category, "instance_id": self.instance_id, "point": [self.x, self.y],
                "bearing_deg": self.bearing_deg, "sector": sector(self.bearing_deg),
                "distance_m": self.distance_m}


@dataclass(frozen=True)
class Grounding:
    """The map's labels matched to scene instances (see the module docstring).

    ``entities``: one per matched (category, instance), in label order; ``by_label`` the
    entity of each label or None; ``doubtful`` bearings that would make a sector unsure:
    unmatched labels and labels of the held category (at their world point)."""

    entities: tuple[Entity, ...]
    by_label: tuple[Entity | None, ...]
    labels: tuple[MapLabel, ...]
    doubtful: tuple[float, ...]


def ground_labels(keyframe: Keyframe, match_m: float) -> Grounding:
    """Match each label of the keyframe's map to the instance it marks (the module's rule)."""
    rendered = keyframe.rendered_map
    labels = tuple(rendered.labels) if rendered is not None else ()
    truth = keyframe.truth
    pose = truth.pose
    entities: dict[tuple[str, int], Entity] = {}
    by_label: list[Entity | None] = []
    doubtful: list[float] = []
    for label in labels:
        x, y = label.world
        candidates = [o for o in truth.objects if o.category == label.category]
        best = min(candidates, key=lambda o: (_footprint_distance(o, x, y), o.instance_id), default=None)
        if label.category == truth.held or best is None or _footprint_distance(best, x, y) > match_m:
            by_label.append(None)
            doubtful.append(bearing_deg(pose, x, y))
            continue
        key = (best.category, best.instance_id)
        if key not in entities:
            cx, cy = best.center[0], best.center[1]
            entities[key] = Entity(best.category, best.instance_id, cx, cy, bearing_deg(pose, cx, cy),
                                   math.hypot(cx - pose.x, cy - pose.y))
        by_label.append(entities[key])
    return Grounding(tuple(entities.values()), tuple(by_label), labels, tuple(doubtful))


def edge_distance_deg(bearing: float) -> float:
    """Degrees from a bearing to the nearest sector edge."""
    off = (bearing - SECTOR_WIDTH / 2) % SECTOR_WIDTH
    return min(off, SECTOR_WIDTH - off)


def _edge_sectors(bearing: float, margin: float) -> set[str]:
    """The two sectors either side of the edge a bearing is within ``margin`` of (none if it is not)."""
    if edge_distance_deg(bearing) >= margin:
        return set()
    return {sector(bearing - margin), sector(bearing + margin)}


def _pick(rng: random.Random, templates: tuple[str, ...]) -> str:
    return templates[rng.randrange(len(templates))]


def _categories_text(categories: list[str]) -> str:
    return ", ".join(categories) if categories else NOTHING


# --------------------------------------------------------------------------- pose

POSE_QUESTIONS = (
    "What is your heading on the map? Answer in degrees, 0° = up on the map, clockwise.",
    "The red arrow is you. Which way are you facing on this map, in degrees clockwise from the top of the image?",
    "Estimate your heading on the map in degrees from 0 to 360, measured clockwise from up.",
)


class PoseSkill:
    """Pose Estimation: the agent's heading θ ∈ [0°, 360°) on the north-up map."""

    skill = "pose"

    def __init__(self, params: PoseSkillParams) -> None:
        self.params = params
        self.needs = frozenset({"north_map", "view"} if params.with_view else {"north_map"})
        self._cadence = _Cadence(params.every)

    def generate(self, keyframe: Keyframe) -> list[SkillSample]:
        rendered = keyframe.north_map
        if not self._cadence.due(keyframe) or rendered is None:
            return []
        rng = keyframe_rng(keyframe, self.skill, self.params.seed)
        world = keyframe.truth.pose.heading_deg
        exact = map_heading_deg(rendered, world)
        heading = _round_to(exact, self.params.resolution_deg)
        images = ("view", "north_map") if self.params.with_view else ("north_map",)
        return [SkillSample(self.skill, _pick(rng, POSE_QUESTIONS), format_deg(heading), images,
                            {"heading_deg": heading, "map_heading_exact_deg": exact, "world_heading_deg": world})]


def make_pose(params: PoseSkillParams, context: BuildContext) -> PoseSkill:
    """Factory of the ``pose`` skill."""
    return PoseSkill(params)


# --------------------------------------------------------------------------- direction

DIRECTION_QUESTIONS = (
    "Where is the {category} relative to you?",
    "In which direction is the {category} from you: " + ", ".join(SECTORS[:-1]) + f" or {SECTORS[-1]}?",
    "The {category} is labelled on the map. Which of the eight directions around you is it in?",
)


class DirectionSkill:
    """Relative Direction: the sector (front, front-right, ...) of one entity labelled on the map."""

    skill = "direction"
    needs = frozenset({"map"})

    def __init__(self, params: DirectionSkillParams) -> None:
        self.params = params
        self._cadence = _Cadence(params.every)

    def candidates(self, grounding: Grounding) -> list[Entity]:
        """Entities that can be asked about: every label of their category marks them, and their
        bearing is clear (far enough from the agent and from a sector edge)."""
        p = self.params
        marked: dict[str, set[Entity | None]] = {}
        for label, entity in zip(grounding.labels, grounding.by_label):
            marked.setdefault(label.category, set()).add(entity)
        out = []
        for category in sorted(marked):
            if len(marked[category]) != 1 or None in marked[category]:
                continue  # labels of one category on two instances, or a doubtful label
            (entity,) = marked[category]
            if entity.distance_m < p.min_distance_m or edge_distance_deg(entity.bearing_deg) < p.margin_deg:
                continue
            out.append(entity)
        return out

    def generate(self, keyframe: Keyframe) -> list[SkillSample]:
        if not self._cadence.due(keyframe) or keyframe.rendered_map is None:
            return []
        candidates = self.candidates(ground_labels(keyframe, self.params.match_m))
        if not candidates:
            return []
        rng = keyframe_rng(keyframe, self.skill, self.params.seed)
        entity = candidates[rng.randrange(len(candidates))]
        question = _pick(rng, DIRECTION_QUESTIONS).format(category=entity.category)
        answer = sector(entity.bearing_deg)
        return [SkillSample(self.skill, question, answer, ("map",), entity.record())]


def make_direction(params: DirectionSkillParams, context: BuildContext) -> DirectionSkill:
    """Factory of the ``direction`` skill."""
    return DirectionSkill(params)


# --------------------------------------------------------------------------- semantic

SEMANTIC_QUESTIONS = (
    "Which objects are on the map?",
    "List the objects labelled on this map.",
    "What objects can you see labelled on the map? Answer with their names.",
)


class SemanticSkill:
    """Semantic Perception: the categories labelled on the map, sorted, comma-separated."""

    skill = "semantic"
    needs = frozenset({"map"})

    def __init__(self, params: SemanticSkillParams) -> None:
        self.params = params
        self._cadence = _Cadence(params.every)

    def generate(self, keyframe: Keyframe) -> list[SkillSample]:
        rendered = keyframe.rendered_map
        if not self._cadence.due(keyframe) or rendered is None or not rendered.labels:
            return []
        rng = keyframe_rng(keyframe, self.skill, self.params.seed)
        categories = sorted({label.category for label in rendered.labels})
        return [SkillSample(self.skill, _pick(rng, SEMANTIC_QUESTIONS), _categories_text(categories), ("map",),
                            {"categories": categories})]


def make_semantic(params: SemanticSkillParams, context: BuildContext) -> SemanticSkill:
    """Factory of the ``semantic`` skill."""
    return SemanticSkill(params)


# --------------------------------------------------------------------------- topology

#: ``{where}`` is a sector name, ``{theta}`` its centre in degrees clockwise from the heading.
TOPOLOGY_QUESTIONS = (
    "What lies to your {where} on the map?",
    "Which objects on the map are to your {where}?",
    "Which objects on the map lie at {theta} clockwise from your heading (within 22.5°)?",
)


class TopologySkill:
    """Topological Reasoning: the labelled categories in one sector around the agent ("nothing" if none)."""

    skill = "topology"
    needs = frozenset({"map"})

    def __init__(self, params: TopologySkillParams) -> None:
        self.params = params
        self._cadence = _Cadence(params.every)

    def unsure_sectors(self, grounding: Grounding) -> set[str]:
        """Sectors whose answer the picture may not settle: an entity near one of their edges, a
        doubtful label in them, or (every sector) an entity too near the agent."""
        p = self.params
        unsure: set[str] = set()
        for entity in grounding.entities:
            if entity.distance_m < p.min_distance_m:
                return set(SECTORS)
            unsure |= _edge_sectors(entity.bearing_deg, p.margin_deg)
        for bearing in grounding.doubtful:
            unsure |= {sector(bearing)} | _edge_sectors(bearing, p.margin_deg)
        return unsure

    def generate(self, keyframe: Keyframe) -> list[SkillSample]:
        if not self._cadence.due(keyframe) or keyframe.rendered_map is None:
            return []
        grounding = ground_labels(keyframe, self.params.match_m)
        if not grounding.labels:
            return []
        unsure = self.unsure_sectors(grounding)
        occupied = {sector(e.bearing_deg) for e in grounding.entities}
        sure = [s for s in SECTORS if s not in unsure]
        full, empty = [s for s in sure if s in occupied], [s for s in sure if s not in occupied]
        if not sure:
            return []
        rng = keyframe_rng(keyframe, self.skill, self.params.seed)
        pool = full if (rng.random() < self.params.p_occupied and full) or not empty else empty
        where = pool[rng.randrange(len(pool))]
        theta = SECTORS.index(where) * SECTOR_WIDTH
        question = _pick(rng, TOPOLOGY_QUESTIONS).format(where=where, theta=format_deg(theta))
        categories = sorted({e.category for e in grounding.entities if sector(e.bearing_deg) == where})
        truth = {"sector": where, "theta_deg": theta, "categories": categories,
                 "entities": [e.record() for e in grounding.entities]}
        return [SkillSample(self.skill, question, _categories_text(categories), ("map",), truth)]


def make_topology(params: TopologySkillParams, context: BuildContext) -> TopologySkill:
    """Factory of the ``topology`` skill."""
    return TopologySkill(params)


# --------------------------------------------------------------------------- breakdown

BREAKDOWN_QUESTIONS = (
    "Break the instruction into subgoals, one per line, numbered.\nInstruction: {instruction}",
    "Instruction: {instruction}\nWhat are the steps to do this? Answer with a numbered list.",
    "Decompose the task into a numbered list of steps (navigate, pickup, put ... in ..., open, close, "
    "toggle_on, toggle_off, slice).\nTask: {instruction}",
)


class BreakdownSkill:
    """Task Breakdown: the instruction (text only) → the episode's subgoals, numbered, one per line.

    Subgoals are written in the decomposer's step form (``navigate Apple``, ``put Apple in
    Fridge``: :func:`~step_plugins.vlm.prompts.describe_subgoal` without the subgoal's own text,
    the form the ``vlm`` decomposer asks for and parses), once per episode: at the keyframe of
    step 0, subgoal 0 (the first decision of an expert trajectory)."""

    skill = "breakdown"
    needs: frozenset[str] = frozenset()

    def __init__(self, params: BreakdownSkillParams) -> None:
        self.params = params

    def generate(self, keyframe: Keyframe) -> list[SkillSample]:
        subgoals = keyframe.episode.subgoals
        if keyframe.step != 0 or keyframe.subgoal_index != 0 or not subgoals:
            return []
        rng = keyframe_rng(keyframe, self.skill, self.params.seed)
        steps = [describe_subgoal(dataclasses.replace(s, text="")) for s in subgoals]
        question = _pick(rng, BREAKDOWN_QUESTIONS).format(instruction=keyframe.episode.instruction)
        answer = "\n".join(f"{i}. {text}" for i, text in enumerate(steps, 1))
        return [SkillSample(self.skill, question, answer, (), {"subgoals": [s.to_dict() for s in subgoals]})]


def make_breakdown(params: BreakdownSkillParams, context: BuildContext) -> BreakdownSkill:
    """Factory of the ``breakdown`` skill."""
    return BreakdownSkill(params)


# --------------------------------------------------------------------------- registration


def register(registry: Any) -> None:
    """Register the five Stream B skills (kind ``skill``) with a :class:`StageRegistry`."""
    registry.add("skill", "pose", f"{_PKG}:make_pose", params=PoseSkillParams,
                 summary="Pose Estimation: the agent's heading on the north-up map, 0° up, clockwise")
    registry.add("skill", "direction", f"{_PKG}:make_direction", params=DirectionSkillParams,
                 summary="Relative Direction: the sector (front, back-left, ...) of an entity labelled on the map")
    registry.add("skill", "semantic", f"{_PKG}:make_semantic", params=SemanticSkillParams,
                 summary="Semantic Perception: the sorted categories labelled on the map")
    registry.add("skill", "topology", f"{_PKG}:make_topology", params=TopologySkillParams,
                 summary="Topological Reasoning: the labelled categories in one sector around the agent")
    registry.add("skill", "breakdown", f"{_PKG}:make_breakdown", params=BreakdownSkillParams,
                 summary="Task Breakdown: the instruction as numbered subgoals, once per episode (text only)")
