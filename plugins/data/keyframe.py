"""What the STEP-CoT components read: a keyframe of an expert trajectory and its ground truth.

A :class:`Keyframe` is one moment at which a planner would be asked: the public
:class:`~step_framework.types.PlannerInput` it would receive (prompted view, markers, the
Annotated Semantic Map rendered for the current subgoal), plus the privileged :class:`Truth`
the teachers, judges and skill generators may use to write and check text. Images are saved
once per keyframe and named by :class:`ImageRefs`; samples refer to them by path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from step_framework.types import Decision, EpisodeSpec, PlannerInput, Pose2D, RenderedMap, SceneObject, Subgoal
from step_framework.vocabulary import Vocabulary

if TYPE_CHECKING:  # the measuring module needs the heuristic's scene tools (cv2); a keyframe does not
    from .sight import Sight

#: The eight sectors of a bearing, clockwise from straight ahead, 45° each.
SECTORS: tuple[str, ...] = ("front", "front-right", "right", "back-right", "back", "back-left", "left", "front-left")


def bearing_deg(pose: Pose2D, x: float, y: float) -> float:
    """Bearing of the point (x, y) from ``pose``: 0 ahead, clockwise positive, in [0, 360).

    World heading is counter-clockwise from +x (the convention of :class:`Pose2D`), so a point
    to the agent's right has a bearing of 90°."""
    world = math.degrees(math.atan2(y - pose.y, x - pose.x))
    return (pose.heading_deg - world) % 360.0


def floor_distance(pose: Pose2D, obj: SceneObject) -> float:
    """Horizontal distance (m) from the agent to the nearest point of ``obj``'s box."""
    dx = max(obj.lo[0] - pose.x, 0.0, pose.x - obj.hi[0])
    dy = max(obj.lo[1] - pose.y, 0.0, pose.y - obj.hi[1])
    return math.hypot(dx, dy)


def sector_centre(name: str) -> float:
    """The bearing (degrees) at the middle of a sector."""
    return 45.0 * SECTORS.index(name)


def sector(bearing: float) -> str:
    """The sector name of a bearing (see :data:`SECTORS`)."""
    return SECTORS[int(((bearing % 360.0) + 22.5) // 45.0) % 8]


@dataclass(frozen=True)
class ImageRefs:
    """Paths (relative to the dataset folder) of a keyframe's saved images."""

    view: str | None = None  # the view the planner prompt shows (marker-prompted or raw)
    map: str | None = None  # the Annotated Semantic Map as the prompt shows it
    north_map: str | None = None  # the same map drawn north-up (pose-estimation questions)


@dataclass(frozen=True)
class Truth:
    """The ground truth at a keyframe (never shown to the model, only used to write and check).

    ``visible`` holds the instances the view shows, by id; ``objects`` every instance of the
    scene with its current box."""

    pose: Pose2D
    objects: tuple[SceneObject, ...]
    visible: dict[int, str]
    held: str | None = None

    def visible_categories(self) -> set[str]:
        return set(self.visible.values())

    def nearest(self, category: str) -> SceneObject | None:
        """The instance of ``category`` nearest to the agent (floor distance), if any."""
        found = [o for o in self.objects if o.category == category]
        if not found:
            return None
        return min(found, key=lambda o: math.hypot(o.center[0] - self.pose.x, o.center[1] - self.pose.y))


@dataclass
class Keyframe:
    """One moment of an expert trajectory as a sample is made from it.

    Attributes:
        episode: the episode with its ground truth (the data engine is privileged).
        step: low-level steps taken before this keyframe.
        subgoal_index: index into ``episode.subgoals`` of the subgoal being worked on.
        planner_input: exactly what the planner would receive here; ``history`` holds the labels
            of the episode's earlier keyframes (what a planner that followed them said).
        truth: privileged state of the scene.
        vocabulary: the environment's household facts.
        images: where this keyframe's images were saved.
        north_map: the map rendered north-up (None unless a skill asked for it).
        label: the answer a planner should give (eq. 9), set once the trajectory is known.
        lookahead: δ* of eq. 9 when ``label`` is a marker, else None.
        trajectory: the samples' ``episode_id`` when it is not the episode's own: an on-policy
            round's run of the episode (``<episode id>@r<round>``), so rounds never share keyframes.
        meta: more ``meta`` fields for its Stream A sample (an on-policy round's driver, failure, ...).
        history_outcomes: one entry per ``planner_input.history`` decision, how it went: None
            (it worked) or a :class:`~step_framework.types.FailureCode` value; None when not
            recorded (the expert's own trajectories). Stored as ``meta.history_outcomes``.
        visited: the floor positions (x, y) of the trajectory's earlier decisions, oldest first
            (None when not known). Stored as ``meta.visits`` (:mod:`.visits`).
        sight: what the loop's view showed of the subgoal's objects, by depth (None without a
            segmentation); measured before the keyframe is made light. Stored as ``meta.sight``
            (:mod:`.sight`).
    """

    episode: EpisodeSpec
    step: int
    subgoal_index: int
    planner_input: PlannerInput
    truth: Truth
    vocabulary: Vocabulary
    images: ImageRefs = field(default_factory=ImageRefs)
    north_map: RenderedMap | None = None
    label: Decision | None = None
    lookahead: int | None = None
    trajectory: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def trajectory_id(self) -> str:
        """The samples' ``episode_id``: the trajectory this keyframe belongs to."""
        return self.trajectory or self.episode.episode_id
    history_outcomes: tuple[str | None, ...] | None = None
    visited: tuple[tuple[float, float], ...] | None = None
    sight: Sight | None = None

    @property
    def subgoal(self) -> Subgoal | None:
        return self.planner_input.subgoal

    @property
    def subgoals(self) -> tuple[Subgoal, ...]:
        return self.planner_input.subgoals

    @property
    def rendered_map(self) -> RenderedMap | None:
        return self.planner_input.rendered_map

    def key(self) -> str:
        """Unique within the dataset: episode, step and subgoal (a stop and the next subgoal's
        first decision can share a step)."""
        return f"{self.trajectory_id}/t{self.step:04d}/g{self.subgoal_index:02d}"
