"""Data passed between stages: plain, typed, numpy-based records.

The nouns are the same everywhere: an *episode* is one task in one scene, an *observation* is
what the agent senses after an action, a *segmentation* labels the observation's pixels, a
*semantic map* is the persistent top-down map, a *rendered map* is the image the planner sees,
*markers* are the numbered traversable points drawn on the view, and a *decision* is what the
planner chooses. Coordinates are metres in a right-handed world frame with z up; map and image
arrays are row-major (row, col).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import math
import warnings
from collections.abc import Collection
from dataclasses import InitVar, dataclass, field
from typing import Any, Literal, TypeVar

import numpy as np

from .errors import StageApiDeprecationWarning

R = TypeVar("R")

# --------------------------------------------------------------------------- serialisation


def _jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return record_to_dict(value)
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value


def record_to_dict(record: Any) -> dict[str, Any]:
    """A record's JSON-ready fields: the one serialisation every record here uses.

    Fields marked ``metadata={"serialize": False}`` (arrays, masks) are left out; enums become
    their values, tuples lists, nested records dicts.
    """
    return {
        f.name: _jsonable(getattr(record, f.name))
        for f in dataclasses.fields(record)
        if f.metadata.get("serialize", True)
    }


def record_from_dict(cls: type[R], data: dict[str, Any]) -> R:
    """The record of type ``cls`` from :func:`record_to_dict`'s output; unknown keys are ignored.

    Lists come back as tuples where the field is a tuple; nested records are the caller's
    (their ``from_dict`` knows their types).
    """
    fields = {f.name: str(f.type) for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    values = {
        k: tuple(v) if isinstance(v, list) and fields[k].startswith("tuple") else v
        for k, v in data.items()
        if k in fields
    }
    return cls(**values)


class Record:
    """Mixin: ``to_dict``/``from_dict`` through :func:`record_to_dict`/:func:`record_from_dict`."""

    def to_dict(self) -> dict[str, Any]:
        return record_to_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Any:
        return record_from_dict(cls, data)


# --------------------------------------------------------------------------- actions


class BaseAction(str, enum.Enum):
    """Navigation actions every environment understands (ALFRED's names)."""

    MOVE_AHEAD = "MoveAhead"
    ROTATE_LEFT = "RotateLeft"
    ROTATE_RIGHT = "RotateRight"
    LOOK_UP = "LookUp"
    LOOK_DOWN = "LookDown"


class Interaction(str, enum.Enum):
    """Object interactions (ALFRED's names); each needs a target."""

    OPEN = "OpenObject"
    CLOSE = "CloseObject"
    PICKUP = "PickupObject"
    PUT = "PutObject"
    TOGGLE_ON = "ToggleObjectOn"
    TOGGLE_OFF = "ToggleObjectOff"
    SLICE = "SliceObject"


class FailureCode(str, enum.Enum):
    """Why an action or a decision failed: the machine-readable twin of the human message.

    Stages branch on these codes, never on message text. Environments report the first
    group through :attr:`Observation.last_action_failure`; the loop adds the last group for
    decisions the local planner could not carry out.
    """

    BLOCKED = "blocked"  # something is in the way of a move
    PITCH_LIMIT = "pitch_limit"  # the camera cannot tilt further
    UNKNOWN_ACTION = "unknown_action"  # the environment has no such action
    NO_TARGET = "no_target"  # the interaction names no valid instance
    NOT_INTERACTABLE = "not_interactable"  # the target does not afford this interaction
    NOT_VISIBLE = "not_visible"  # the target is not in view
    OUT_OF_REACH = "out_of_reach"  # the target is too far away
    HANDS_FULL = "hands_full"  # already holding something
    NOT_HELD = "not_held"  # needs a held object (or a held tool) and there is none
    TARGET_HELD = "target_held"  # the target is the held object itself
    INSIDE_CLOSED = "inside_closed"  # the target is inside something closed
    CLOSED = "closed"  # the receptacle is closed
    OPEN = "open"  # the target must be closed first
    NO_ROOM = "no_room"  # no free place in/on the receptacle
    NOT_STANDING = "not_standing"  # a movable receptacle must stand somewhere first
    ALREADY = "already"  # the target already is in the requested state
    UNREACHABLE = "unreachable"  # the local planner finds no path to the goal
    NOT_REACHED = "not_reached"  # the local planner ran out of moves before the goal
    MARKER_NOT_IN_VIEW = "marker_not_in_view"  # the chosen marker is not on the current view
    OTHER = "other"  # the environment failed the action without saying why


@dataclass(frozen=True)
class Action(Record):
    """One low-level action sent to the environment.

    ``name`` is a :class:`BaseAction` or :class:`Interaction` value. An interaction names its
    target by instance id, by a boolean pixel mask over the last observation, or both; the
    environment decides whether the target is valid.
    """

    name: str
    object_id: int | None = None
    mask: np.ndarray | None = field(default=None, compare=False, repr=False, metadata={"serialize": False})

    @property
    def is_interaction(self) -> bool:
        return self.name in INTERACTION_NAMES


BASE_ACTION_NAMES = frozenset(a.value for a in BaseAction)
INTERACTION_NAMES = frozenset(a.value for a in Interaction)


# --------------------------------------------------------------------------- poses and views


@dataclass(frozen=True)
class Pose2D(Record):
    """Agent pose on the floor plane: position in metres, heading in degrees.

    Heading 0 points along world +x, 90 along +y (counter-clockwise, seen from above).
    """

    x: float
    y: float
    heading_deg: float


@dataclass
class Observation:
    """What the agent senses after ``reset`` or an action.

    Attributes:
        rgb: H×W×3 uint8 colour image.
        depth: H×W float32 metric depth along the camera's optical axis (0 where nothing hit).
        intrinsics: 3×3 pinhole matrix K (pixels).
        camera_to_world: 4×4 extrinsics mapping camera coordinates (OpenCV convention:
            x right, y down, z forward) to world coordinates.
        pose: the agent's floor pose.
        instance_ids: optional H×W int32 ground-truth instance ids (0 = background / none);
            ground truth: read only by oracle perception (the ``gt`` segmenter).
        instance_categories: category name of each instance id in ``instance_ids``, for the
            instances in this frame only (ground truth, like ``instance_ids``).
        held_object: category of the held object, or None.
        held_object_id: instance id of the held object (in ``instance_ids``), or None
            (ground truth, like ``instance_ids``).
        last_action_success: whether the previous action succeeded (True after reset).
        last_action_failure: why it failed (None when it succeeded); stages branch on this.
        last_action_message: the environment's words for the previous action, for people
            ('' if none); never parsed by stages.
        camera_pitch_deg: downward pitch of the camera (positive looks down).
        step: number of low-level actions taken so far in the episode.
        info: environment-specific extras (never required by other stages); a stage that is
            not privileged sees only the keys its environment declares public
            (:func:`~step_framework.stages.public_info_keys`).
    """

    rgb: np.ndarray
    depth: np.ndarray
    intrinsics: np.ndarray
    camera_to_world: np.ndarray
    pose: Pose2D
    instance_ids: np.ndarray | None = None
    instance_categories: dict[int, str] = field(default_factory=dict)
    held_object: str | None = None
    held_object_id: int | None = None
    last_action_success: bool = True
    last_action_failure: FailureCode | None = None
    last_action_message: str = ""
    camera_pitch_deg: float = 0.0
    step: int = 0
    info: dict[str, Any] = field(default_factory=dict)

    def without_ground_truth(self, public_info: Collection[str] = ()) -> Observation:
        """The observation as a stage that is not privileged sees it: no simulator instance ids,
        no instance categories, no held-object id (what is held, ``held_object``, stays), and of
        ``info`` only the keys in ``public_info`` (those the environment declares public)."""
        info = {key: value for key, value in self.info.items() if key in public_info}
        return dataclasses.replace(self, instance_ids=None, instance_categories={}, held_object_id=None, info=info)

    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])


# --------------------------------------------------------------------------- perception


@dataclass
class Segmentation:
    """Per-pixel labels for one observation.

    Attributes:
        class_ids: H×W int32 index into ``categories`` (-1 = unlabelled).
        categories: the category vocabulary ``class_ids`` indexes.
        traversable: H×W bool mask of walkable floor (the paper's ground/carpet mask).
        instance_ids: optional H×W int32 instance ids (0 = none), the segmenter's own numbering.
        scores: optional per-pixel confidence in [0, 1].
        held: optional H×W bool mask of the object the agent carries, where the segmenter
            can tell (the mapper keeps it off the map).
    """

    class_ids: np.ndarray
    categories: tuple[str, ...]
    traversable: np.ndarray
    instance_ids: np.ndarray | None = None
    scores: np.ndarray | None = None
    held: np.ndarray | None = None

    def mask_of(self, category: str) -> np.ndarray:
        """Boolean mask of the pixels labelled ``category`` (all False if unknown)."""
        if category not in self.categories:
            return np.zeros(self.class_ids.shape, dtype=bool)
        return self.class_ids == self.categories.index(category)


@dataclass(frozen=True)
class Marker:
    """A numbered traversable point drawn on the view (Set-of-Mark)."""

    marker_id: int
    pixel: tuple[float, float]  # (u, v) = (column, row) in the observation
    world: tuple[float, float, float]
    grid_index: tuple[int, int] = (0, 0)  # (n depth index, m lateral index)


@dataclass
class MarkerSet:
    """The prompted view and its markers, keyed by marker id."""

    image: np.ndarray
    markers: dict[int, Marker]

    def world_point(self, marker_id: int) -> tuple[float, float, float]:
        return self.markers[marker_id].world


@dataclass(frozen=True, eq=False)
class GridStamp:
    """Which grid, at which revision (:meth:`SemanticMap.stamp`): what a stage keeps beside what
    it computed from a grid, to know whether that still holds. It holds the grid object itself,
    so that another grid can never pass for it."""

    grid: np.ndarray
    revision: int

    def matches(self, semantic_map: SemanticMap) -> bool:
        """Whether ``semantic_map``'s grid is this grid, unchanged since the stamp was taken."""
        return semantic_map.grid is self.grid and semantic_map.revision == self.revision


@dataclass
class SemanticMap:
    """The persistent top-down map M_t ∈ {0,1}^{(C+2)×H×W}.

    Channel 0 is obstacle, channel 1 explored, channels 2… are ``categories`` in order.
    Cell (row, col) covers world x in [origin_x + col·res, …) and y in [origin_y + row·res, …).

    Attributes:
        grid: (C+2)×H×W uint8 or bool array.
        categories: names of the category channels.
        resolution: metres per cell.
        origin: world (x, y) of cell (0, 0)'s corner.
        agent_pose: the agent's pose when the map was last updated.
        trajectory: past agent positions (world x, y).
        visited: optional H×W bool mask of the cells the agent has stood on (known free, so
            local planners may plan through them even where the map saw an obstacle).
        revision: a count the mapper raises whenever ``grid``'s contents change (not for
            ``agent_pose``, ``trajectory`` or ``visited``), so that a stage may keep what it
            computed from the grid while the same grid object keeps the same revision; None
            (the default): the mapper does not say, and nothing may be kept.
    """

    grid: np.ndarray
    categories: tuple[str, ...]
    resolution: float
    origin: tuple[float, float]
    agent_pose: Pose2D
    trajectory: list[tuple[float, float]] = field(default_factory=list)
    visited: np.ndarray | None = None
    revision: int | None = None

    OBSTACLE = 0
    EXPLORED = 1

    def stamp(self) -> GridStamp | None:
        """The grid and its revision, to check later with :meth:`GridStamp.matches`; None when
        the map gives no revision (then nothing computed from the grid may be kept)."""
        return None if self.revision is None else GridStamp(self.grid, self.revision)

    @property
    def obstacle(self) -> np.ndarray:
        return self.grid[self.OBSTACLE]

    @property
    def explored(self) -> np.ndarray:
        return self.grid[self.EXPLORED]

    def category_channel(self, category: str) -> np.ndarray | None:
        if category not in self.categories:
            return None
        return self.grid[2 + self.categories.index(category)]

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        # math.floor, not np.floor: the same integer, without a numpy scalar round trip (local
        # planners call this per sample of every candidate move)
        col = math.floor((x - self.origin[0]) / self.resolution)
        row = math.floor((y - self.origin[1]) / self.resolution)
        return row, col

    def cell_to_world(self, row: float, col: float) -> tuple[float, float]:
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (row + 0.5) * self.resolution,
        )


@dataclass(frozen=True)
class MapLabel:
    """A category label placed on the rendered map."""

    category: str
    anchor_pixel: tuple[float, float]  # (u, v) of the labelled region on the map image
    label_pixel: tuple[float, float]  # (u, v) where the text box is centred
    box: tuple[float, float, float, float]  # text box (u0, v0, u1, v1)
    world: tuple[float, float]


@dataclass
class RenderedMap:
    """The Annotated Semantic Map image G_t the planner sees.

    ``world_to_pixel`` is a 3×3 affine matrix taking homogeneous world (x, y, 1) to image
    (u, v, 1); ``pixel_to_world`` is its inverse.
    """

    image: np.ndarray
    labels: list[MapLabel]
    world_to_pixel: np.ndarray
    heading_normalized: bool = True

    @property
    def pixel_to_world(self) -> np.ndarray:
        return np.linalg.inv(self.world_to_pixel)


# --------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class Subgoal(Record):
    """One step of a decomposed instruction, e.g. ``Subgoal("navigate", "Apple")``.

    ``action`` is one of navigate, pickup, put, open, close, toggle_on, toggle_off, slice,
    clean, heat, cool, look (environments may add more); ``target`` is a category name and
    ``receptacle`` an optional second category (put the target *in/on* the receptacle).
    """

    action: str
    target: str | None = None
    receptacle: str | None = None
    text: str = ""

    @property
    def aimed_at(self) -> str | None:
        """The category this subgoal's interaction acts on: a put's receptacle (where the held
        target goes), else the target. The one home of that rule: planners, labels, teachers
        and features all ask here."""
        return self.receptacle if self.action == "put" and self.receptacle else self.target


#: The interaction that carries out each primitive subgoal action (navigate needs none).
SUBGOAL_INTERACTIONS: dict[str, str] = {
    "pickup": Interaction.PICKUP.value,
    "put": Interaction.PUT.value,
    "open": Interaction.OPEN.value,
    "close": Interaction.CLOSE.value,
    "toggle_on": Interaction.TOGGLE_ON.value,
    "toggle_off": Interaction.TOGGLE_OFF.value,
    "slice": Interaction.SLICE.value,
}

#: The words people use for each subgoal action (``clean``/``heat``/``cool`` are macros an
#: environment expands), in the order parsers try them: switching before the bare verbs
#: ("turn on" before "turn"), placing before taking, walking last. None is a word that only an
#: environment's held-out phrasings use (tests/plugins/test_reserved_phrasings.py).
SUBGOAL_VERBS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("toggle_on", ("turn on", "power on", "activate", "toggle on", "toggle_on")),
    ("toggle_off", ("turn off", "power off", "deactivate", "toggle off", "toggle_off")),
    ("open", ("open",)),
    ("close", ("close",)),
    ("slice", ("slice", "chop")),
    ("put", ("put", "place", "drop", "leave")),
    ("pickup", ("pick up", "pickup", "pick_up", "take", "lift", "get")),
    ("navigate", ("navigate to", "go to", "walk to", "goto", "go", "walk", "head", "move", "turn", "navigate",
                  "find", "locate", "approach")),
    ("clean", ("clean", "wash", "rinse")),
    ("heat", ("heat", "warm", "cook")),
    ("cool", ("cool", "chill")),
)


def opaque_id(kind: str, value: str) -> str:
    """``kind`` + a hash of ``value``: an id that names a thing without saying how it was made."""
    return f"{kind}-{hashlib.sha256(f'step:{kind}:{value}'.encode()).hexdigest()[:16]}"


def public_seed(episode_id: str) -> int:
    """The per-episode seed stages get: a hash of the (public) episode id, in [0, 2**31).

    It reveals nothing the id does not, so no stage can regenerate a scene from it."""
    return int.from_bytes(hashlib.sha256(f"step:seed:{episode_id}".encode()).digest()[:8], "big") % 2**31


@dataclass(frozen=True)
class Episode(Record):
    """What every stage may know about an episode: the task as a person would hand it over.

    Attributes:
        episode_id: unique within the split; results are keyed by it.
        instruction: the natural-language goal.
        step_instructions: the step-by-step form, where the benchmark provides one.
        seed: deterministic per-episode seed for every stage's randomness
            (:func:`public_seed` of the id: no generator seed of the scene).
        scene_id: which scene the episode plays in, as an opaque id (:func:`opaque_id` of the
            environment's own): equal for episodes of one scene, seen and unseen scenes differ.
    """

    episode_id: str
    instruction: str
    step_instructions: tuple[str, ...] = ()
    seed: int = 0
    scene_id: str = ""


@dataclass(frozen=True)
class EpisodeSpec(Record):
    """The benchmark's whole record of an episode: what every stage may know, and the ground truth.

    Only the environment, the scorer and stages registered as *privileged* (the expert planner,
    the oracle decomposer) see this record; every other stage gets :meth:`public`, an
    :class:`Episode` with no field that leads to the ground truth.

    Attributes:
        episode_id, instruction, step_instructions: as in :class:`Episode`.
        seed: ground truth: the environment's seed of the episode (it may lead to the scene);
            stages get :func:`public_seed` instead.
        scene_id: ground truth: the environment's name of the scene (it may be a generator
            seed); stages get its :func:`opaque_id`.
        task_type: ground truth: e.g. ``pick_and_place_simple`` or ``objectnav``.
        subgoals: ground truth: the decomposition (the paper's Oracle Goal setting).
        expert_length: ground truth: L*, the expert's action count (path-length weighting).
        shortest_path_m: ground truth: geodesic length of the shortest path to the success region
            (SPL); set for navigation episodes only, which is what marks them for SPL.
        info: environment-specific ground truth (scene seeds, task slots, expert actions, goal
            conditions), JSON-serialisable.
    """

    episode_id: str
    task_type: str
    instruction: str
    subgoals: tuple[Subgoal, ...] = ()
    expert_length: int | None = None
    shortest_path_m: float | None = None
    seed: int = 0
    info: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    step_instructions: tuple[str, ...] = ()
    scene_id: str = ""

    def public(self) -> Episode:
        """The part every stage may read: the ids made opaque, the seed derived from the id."""
        scene = opaque_id("scene", self.scene_id) if self.scene_id else ""
        return Episode(self.episode_id, self.instruction, self.step_instructions, public_seed(self.episode_id), scene)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeSpec:
        spec = record_from_dict(cls, data)
        subgoals = tuple(s if isinstance(s, Subgoal) else Subgoal.from_dict(s) for s in spec.subgoals)
        return dataclasses.replace(spec, subgoals=subgoals)


@dataclass(frozen=True)
class SceneObject(Record):
    """One object instance as the simulator knows it, wherever it is (seen or not).

    Ground truth: environments that offer ``scene_objects()`` hand these only to privileged
    code (an expert, the STEP-CoT data engine). ``lo``/``hi`` are the world axis-aligned box.
    """

    instance_id: int
    category: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    @property
    def center(self) -> tuple[float, float, float]:
        return tuple((a + b) / 2 for a, b in zip(self.lo, self.hi))  # type: ignore[return-value]


@dataclass(frozen=True)
class GoalStatus(Record):
    """How far the episode's goal conditions are met right now.

    ``extra`` holds what the environment reports about the goal for the result (the loop copies
    the final status's into ``EpisodeResult.extra``), e.g. ObjectNav's ``target_room``."""

    conditions_met: int
    conditions_total: int
    success: bool
    extra: dict[str, Any] = field(default_factory=dict, hash=False)

    @property
    def fraction(self) -> float:
        return self.conditions_met / self.conditions_total if self.conditions_total else 0.0


# --------------------------------------------------------------------------- planning

DecisionKind = Literal["marker", "base_action", "interaction", "navigate", "stop"]


@dataclass
class PlannerInput:
    """Everything the planner model sees at one decision step.

    Attributes:
        instruction: the episode's instruction.
        subgoal: the current subgoal (None when no decomposer is configured).
        subgoals: the full decomposition, and ``subgoal_index`` the current position in it.
        observation: the raw observation (planners that see only RGB use ``observation.rgb``).
        prompted_view: the view with markers drawn (None without a marker prompter).
        markers: the markers behind ``prompted_view`` (empty without a marker prompter).
        semantic_map: the persistent map (None without a mapper).
        rendered_map: the Annotated Semantic Map (None without a renderer).
        segmentation: the segmentation of ``observation`` (None without a segmenter).
        history: decisions taken so far in this episode, oldest first.
        failure: why the previous decision failed (None if it went fine or there was none).
        feedback: the same in words, for prompts and people ('' if it went fine).
        episode: the episode being run: its public :class:`Episode` (the whole
            :class:`EpisodeSpec` only for a privileged planner).
        step: low-level actions taken so far.
    """

    instruction: str
    observation: Observation
    episode: Episode
    subgoal: Subgoal | None = None
    subgoals: tuple[Subgoal, ...] = ()
    subgoal_index: int = 0
    prompted_view: np.ndarray | None = None
    markers: dict[int, Marker] = field(default_factory=dict)
    semantic_map: SemanticMap | None = None
    rendered_map: RenderedMap | None = None
    segmentation: Segmentation | None = None
    history: list[Decision] = field(default_factory=list)
    failure: FailureCode | None = None
    feedback: str = ""
    step: int = 0

    @property
    def subgoals_left(self) -> int | None:
        """How many subgoals of ``subgoals`` follow the current one (None without a subgoal)."""
        if self.subgoal is None or not self.subgoals:
            return None
        return max(len(self.subgoals) - 1 - self.subgoal_index, 0)


@dataclass(frozen=True)
class Decision(Record):
    """What the planner chose: one of the paper's decisions (eq. 8).

    ``kind`` selects which field carries the choice:

    * ``marker``: walk to ``marker_id`` (through the local planner);
    * ``base_action``: execute ``action`` (a :class:`BaseAction` value) as is;
    * ``interaction``: execute ``action`` (an :class:`Interaction` value) on ``target``
      (a category), optionally pinned to ``target_id`` or ``target_pixel`` (u, v);
    * ``navigate``: walk towards the mapped cells of category ``target`` (local planner);
    * ``stop``: the current subgoal is done (the episode ends after the last one).

    A subgoal ends in one of two ways, both decided by :func:`ends_subgoal`: the planner
    says ``stop``, or the interaction the subgoal names (:data:`SUBGOAL_INTERACTIONS`)
    succeeds.
    """

    kind: DecisionKind
    marker_id: int | None = None
    action: str | None = None
    target: str | None = None
    target_id: int | None = None
    target_pixel: tuple[int, int] | None = None
    #: Deprecated since 0.2.0, refused from 0.3.0: the reasoning belongs in
    #: :attr:`PlannerReply.reasoning`. Still accepted (with a warning) and carried there by the loop.
    reasoning: InitVar[str | None] = None

    def __post_init__(self, reasoning: str | None) -> None:
        if reasoning is not None:
            warnings.warn(
                "Decision(reasoning=...) is deprecated: return PlannerReply(decision, reasoning=...) from decide "
                "(step_framework.types.PlannerReply); refused from 0.3.0 (CHANGELOG.md, 0.2.0)",
                StageApiDeprecationWarning,
                stacklevel=3,
            )
            object.__setattr__(self, "_reasoning", str(reasoning))

    @property
    def deprecated_reasoning(self) -> str:
        """What a planner written for 0.1.0 passed as ``reasoning=`` ('' otherwise)."""
        return self.__dict__.get("_reasoning", "")

    def describe(self) -> str:
        """Short human-readable form, e.g. ``marker 7`` or ``PickupObject Apple``."""
        if self.kind == "marker":
            return f"marker {self.marker_id}"
        if self.kind == "base_action":
            return str(self.action)
        if self.kind == "interaction":
            return f"{self.action} {self.target or self.target_id}"
        if self.kind == "navigate":
            return f"navigate {self.target}"
        return "stop"


def ends_subgoal(subgoal: Subgoal | None, decision: Decision, succeeded: bool) -> bool:
    """Whether ``decision`` finishes ``subgoal``: a stop, or the subgoal's own interaction done."""
    if decision.kind == "stop":
        return True
    return (
        succeeded
        and subgoal is not None
        and decision.kind == "interaction"
        and SUBGOAL_INTERACTIONS.get(subgoal.action) == decision.action
    )


@dataclass(frozen=True)
class PlannerReply(Record):
    """One planner call: the decision, the reasoning behind it, and what the call cost.

    Attributes:
        decision: the choice.
        reasoning: the chain of thought that led to it ('' if the planner writes none).
        raw_text: the model's whole answer, as generated ('' for planners without one).
        parse_failed: the answer could not be read and ``decision`` is a fallback.
        tokens_in: prompt tokens (0 for planners without a model).
        tokens_out: generated tokens.
        latency_ms: how long the call took, if the planner timed itself (the loop times
            the call when it is None).
    """

    decision: Decision
    reasoning: str = ""
    raw_text: str = ""
    parse_failed: bool = False
    tokens_in: int = 0
    tokens_out: int = 0
    latency_ms: float | None = None

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PlannerReply:
        reply = record_from_dict(cls, data)
        if isinstance(reply.decision, dict):
            return dataclasses.replace(reply, decision=Decision.from_dict(reply.decision))
        return reply


@dataclass(frozen=True)
class NavigationGoal:
    """Where the local planner should take the agent.

    Either a world ``point`` (x, y), e.g. a marker's ground point, or every mapped cell of
    ``category``; the goal counts as reached within ``tolerance_m``.
    """

    point: tuple[float, float] | None = None
    category: str | None = None
    tolerance_m: float = 0.25


@dataclass(frozen=True)
class LocalPlan:
    """The local planner's answer for one step towards a goal.

    ``status`` is ``"move"`` (execute ``action``), ``"reached"`` (goal within tolerance) or
    ``"unreachable"`` (no path on the current map; ``message`` says why).
    """

    status: Literal["move", "reached", "unreachable"]
    action: str | None = None
    distance_m: float | None = None
    message: str = ""


# --------------------------------------------------------------------------- results

#: Fields of :class:`EpisodeResult` measured with the wall clock: the only ones that differ
#: between two runs of the same recipe and seed.
WALL_CLOCK_FIELDS: tuple[str, ...] = ("duration_s", "environment_s", "planner_latency_ms")


@dataclass
class EpisodeResult(Record):
    """One finished episode, as written to ``results.jsonl``."""

    episode_id: str
    task_type: str
    success: bool = False
    conditions_met: int = 0
    conditions_total: int = 0
    steps: int = 0
    expert_length: int | None = None
    path_length_m: float = 0.0
    shortest_path_m: float | None = None
    planner_calls: int = 0
    planner_latency_ms: float = 0.0
    tokens_in: int = 0
    tokens_out: int = 0
    parse_failures: int = 0
    failed_actions: int = 0
    stop_reason: str = ""
    duration_s: float = 0.0
    environment_s: float = 0.0  # of duration_s: the environment's reset and steps (wall clock)
    error: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)
