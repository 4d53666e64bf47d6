"""STEP-lite's input encoding: the prompted view, the Annotated Semantic Map and the subgoal as arrays.

One definition serves training (from a STEP-CoT sample: its saved images and ``meta.points``)
and inference (from a :class:`~step_framework.types.PlannerInput` through the same prompt the
``qwen_vl`` planner would send). The ASM's text labels are read as what they are, positions of
named categories: the subgoal's target and receptacle become heat channels on the map and a
few geometric features (where the nearest label of each lies from the agent and from each
marker). Every label is also kept as (category, pixel), so that a where-to-look head can read
which categories the map shows where. Everything else the model sees is pixels, plus the failure
code of the last decision and how each recent decision went.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from step_framework.types import BaseAction, Decision, FailureCode, Interaction, Subgoal
from step_plugins.data.sight import REACH_M, ObjectSight, Sight
from step_plugins.data.visits import Visits
from step_plugins.vlm.pointing import PromptPoints

VIEW_HW: tuple[int, int] = (60, 80)  # the view as the model sees it (rows, cols)
MAP_SIDE: int = 64  # the map square (agent at the centre) as the model sees it
MAX_MARKERS: int = 48
HISTORY: int = 8
MAX_LABELS: int = 32  # map labels kept as (category, pixel), in the renderer's order
HEAT_SIGMA: float = 3.0  # label blob radius, in model map pixels

#: Subgoal actions (see :class:`~step_framework.types.Subgoal`); index 0 is "unknown".
SUBGOAL_ACTIONS: tuple[str, ...] = ("<unk>", "navigate", "pickup", "put", "open", "close", "toggle_on",
                                    "toggle_off", "slice", "clean", "heat", "cool", "look")

#: Decision classes of the kind head. A marker is chosen by the pointer head; ``interact``
#: carries out the subgoal's own interaction on its object; ``open`` and ``close`` (a model with
#: the ``containers`` part only) open or close a container in view, whose category the container
#: head picks; ``navigate`` (the ``navigate`` part, which needs ``containers``) walks to a
#: category the map shows, which the destination head picks.
CHOICES: tuple[str, ...] = ("marker", "MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "interact", "stop",
                            "open", "close", "navigate")
MARKER, INTERACT, STOP, OPEN, CLOSE, NAVIGATE = 0, 6, 7, 8, 9, 10
#: The interaction each container choice carries out (:class:`~step_framework.types.Interaction`).
CONTAINER_ACTIONS: dict[int, str] = {OPEN: Interaction.OPEN.value, CLOSE: Interaction.CLOSE.value}
#: The container choice of each of those interactions.
CONTAINER_CHOICES: dict[str, int] = {action: choice for choice, action in CONTAINER_ACTIONS.items()}


def choice_count(containers: bool, navigate: bool = False) -> int:
    """How many of :data:`CHOICES` a kind head has: a model without ``containers`` stops before
    ``open``, one without ``navigate`` before ``navigate``."""
    if navigate:
        return len(CHOICES)
    return NAVIGATE if containers else OPEN

#: History tokens: what each earlier decision was, from its ``kind`` and ``action``
#: (:func:`history_token`); ``other`` is a navigate decision or an unknown base action.
HISTORY_TOKENS: tuple[str, ...] = ("<pad>", "marker", "MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown",
                                   "interaction", "stop", "other")
_BASE_ACTIONS = frozenset(a.value for a in BaseAction)

#: The failure input: index 0 is "the last decision went fine (or there was none)".
FAILURES: tuple[str, ...] = ("<none>", *(code.value for code in FailureCode))
#: How each earlier decision went, aligned with the history tokens: 0 pads, 1 is "it worked".
OUTCOMES: tuple[str, ...] = ("<pad>", "ok", *(code.value for code in FailureCode))

#: Geometry per marker: view (u, v), map (u, v) about the agent, then target and receptacle
#: offsets (dx, dy, distance, found) from the marker on the map.
MARKER_FEATURES: int = 4 + 8
#: Global geometry: target and receptacle offsets from the agent (dx, dy, distance, found).
GLOBAL_FEATURES: int = 8

#: What the view shows by depth (``model.sight``, :mod:`step_plugins.data.sight`): whether it was
#: measured, then for the target and the receptacle: seen, in reach, range and floor distance
#: (/ :data:`SIGHT_RANGE_M`), bearing (/ 90°), middle pixel (u, v in -1..1); then the free floor ahead
#: (/ :data:`SIGHT_RANGE_M`).
SIGHT_FEATURES: int = 1 + 2 * 7 + 1
SIGHT_RANGE_M: float = 5.0


def _object_sight(seen: ObjectSight | None) -> list[float]:
    if seen is None:
        return [0.0] * 7
    far = min(seen.range_m if seen.range_m is not None else SIGHT_RANGE_M, SIGHT_RANGE_M)
    distance = min(seen.distance_m if seen.distance_m is not None else SIGHT_RANGE_M, SIGHT_RANGE_M)
    return [1.0, float(seen.range_m is not None and seen.range_m <= REACH_M), far / SIGHT_RANGE_M,
            distance / SIGHT_RANGE_M, max(-2.0, min(2.0, seen.bearing_deg / 90.0)), 2 * seen.u - 1, 2 * seen.v - 1]


def sight_features(sight: Sight | None, target: str | None, receptacle: str | None) -> np.ndarray:
    """The :data:`SIGHT_FEATURES` vector of ``sight`` for the model's two categories (all zero when
    not measured: a sample made before ``meta.sight`` existed, or no segmentation)."""
    out = np.zeros(SIGHT_FEATURES, dtype=np.float32)
    if sight is None:
        return out
    out[0] = 1.0
    out[1:8] = _object_sight(sight.objects.get(target) if target else None)
    out[8:15] = _object_sight(sight.objects.get(receptacle) if receptacle else None)
    out[15] = min(sight.clear_ahead_m, SIGHT_RANGE_M) / SIGHT_RANGE_M
    return out


#: Where the subgoal sits in the plan: 0 is unknown (no subgoal, or a sample made before it was
#: stored), then 1 + how many subgoals follow it, capped. An ObjectNav episode's navigation is its
#: last subgoal and ends closer to the object than a navigation that an interaction follows.
PLAN_POSITIONS: int = 4


#: How long the planner has been at its subgoal: the decisions taken for it before this one, in
#: doubling buckets (0, 1, 2-3, 4-7, 8-15, 16-31, 32 or more). The search teacher opens
#: containers only after some exploring without finding the object (the heuristic's
#: ``search_after_explores``): from the view and the map alone a fresh search and a long one look alike.
AGE_BUCKETS: int = 7


def subgoal_age(decisions: int | None) -> int:
    """The :data:`AGE_BUCKETS` index for ``decisions`` earlier decisions of the same subgoal."""
    return 0 if not decisions or decisions < 0 else min(int(decisions).bit_length(), AGE_BUCKETS - 1)


def search_age(search_decisions: int | None) -> int:
    """The ``unknown_for`` input: 0 while the subgoal's object is known (None), else 1 + the
    :func:`subgoal_age` of the decisions its subgoal took while it was not known."""
    return 0 if search_decisions is None else 1 + min(subgoal_age(search_decisions), AGE_BUCKETS - 2)


#: The ``tilt`` input tells camera tilts apart up to this many looks either way (more count as this many).
TILT_RANGE: int = 4
_TILTS: dict[str, int] = {"LookDown": 1, "LookUp": -1}


def camera_tilt(history: Sequence[Decision], outcomes: Sequence[FailureCode | str | None] | None = None) -> int:
    """How many looks down minus looks up of ``history`` worked (``outcomes`` aligned with its end, as
    for :func:`outcome_tokens`; None: every one did), clamped to ±:data:`TILT_RANGE`: how far the
    camera is tilted from the pitch the episode began with, in looks."""
    known = list(outcomes)[-len(history):] if outcomes is not None and history else []
    known = [None] * (len(history) - len(known)) + known
    tilt = sum(_TILTS.get(str(d.action), 0) for d, code in zip(history, known)
               if d.kind == "base_action" and code is None)
    return max(-TILT_RANGE, min(TILT_RANGE, tilt))


def plan_position(subgoals_left: int | None) -> int:
    """The :data:`PLAN_POSITIONS` index for ``subgoals_left`` subgoals after the current one."""
    return 0 if subgoals_left is None or subgoals_left < 0 else 1 + min(subgoals_left, PLAN_POSITIONS - 2)


@dataclass
class LiteInput:
    """One decision's encoded input (numpy; a batch stacks each field).

    ``map_rgb`` is the map square without label heat; :func:`heat` draws a category's labels
    so that one map can be queried for any category (Stream B asks about others)."""

    view: np.ndarray  # uint8 [3, H, W]
    map_rgb: np.ndarray  # uint8 [3, S, S]
    heat: np.ndarray  # float32 [2, S, S]: target, receptacle
    markers: np.ndarray  # float32 [MAX_MARKERS, MARKER_FEATURES]
    marker_ids: np.ndarray  # int64 [MAX_MARKERS], -1 where no marker
    geometry: np.ndarray  # float32 [GLOBAL_FEATURES]
    tokens: np.ndarray  # int64 [4]: subgoal action, target, receptacle, holding (0/1)
    history: np.ndarray  # int64 [HISTORY]
    label_cats: np.ndarray  # int64 [MAX_LABELS]: category index of each map label, -1 where none
    label_uv: np.ndarray  # float32 [MAX_LABELS, 2]: its model-map pixel (x, y)
    failure: np.ndarray  # int64 [1]: FAILURES index of the last decision's failure
    outcomes: np.ndarray  # int64 [HISTORY]: OUTCOMES index of each history decision
    plan: np.ndarray  # int64 [1]: plan_position of the subgoal
    visits: np.ndarray  # float32 [MAX_MARKERS]: log(1 + earlier decisions near each marker row)
    visits_here: np.ndarray  # float32 [1]: log(1 + earlier decisions near the agent)
    age: np.ndarray  # int64 [1]: subgoal_age of the decisions taken for the subgoal before this one
    unknown_for: np.ndarray  # int64 [1]: search_age: how long the subgoal has searched for an object still not known
    subgoal_memory: np.ndarray  # uint8 [2, categories]: the categories walked to (row 0) and opened (row 1) for the subgoal
    tilt: np.ndarray  # int64 [1]: camera_tilt + TILT_RANGE: the camera's looks down minus up so far
    sight: np.ndarray  # float32 [SIGHT_FEATURES]: sight_features, what the view shows by depth


@dataclass(frozen=True)
class SubgoalMemory:
    """What the planner did for its current subgoal before this decision: the categories it
    walked to (``navigate``) and the ones it opened."""

    walked: frozenset[str] = frozenset()
    opened: frozenset[str] = frozenset()

    def after(self, decision: Mapping[str, Any]) -> SubgoalMemory:
        """The memory once ``decision`` (a decision record: ``kind``, ``action``, ``target``) is taken."""
        target = decision.get("target")
        if not target:
            return self
        if decision.get("kind") == "navigate":
            return SubgoalMemory(self.walked | {str(target)}, self.opened)
        if decision.get("kind") == "interaction" and decision.get("action") == Interaction.OPEN.value:
            return SubgoalMemory(self.walked, self.opened | {str(target)})
        return self

    def encode(self, categories: Categories) -> np.ndarray:
        """[2, len(categories)] uint8 multi-hots (an unknown category counts at index 0)."""
        out = np.zeros((2, len(categories)), dtype=np.uint8)
        for row, names in enumerate((self.walked, self.opened)):
            for name in names:
                out[row, categories.index(name)] = 1
        return out


class Categories:
    """Category name -> index; 0 is unknown (a category the model never saw)."""

    def __init__(self, names: Sequence[str]) -> None:
        self.names = ("<unk>", *sorted(set(names) - {"<unk>"}))
        self._index = {n: i for i, n in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str | None) -> int:
        return self._index.get(name or "", 0)


def history_token(decision: Decision) -> int:
    """The :data:`HISTORY_TOKENS` index of one earlier decision, from its record fields."""
    if decision.kind == "base_action":
        name = str(decision.action) if decision.action in _BASE_ACTIONS else "other"
    elif decision.kind in ("marker", "interaction", "stop"):
        name = decision.kind
    else:
        name = "other"
    return HISTORY_TOKENS.index(name)


def history_tokens(history: Sequence[Decision]) -> np.ndarray:
    """The last :data:`HISTORY` decisions, oldest first, left-padded."""
    out = np.zeros(HISTORY, dtype=np.int64)
    recent = list(history)[-HISTORY:]
    for i, decision in enumerate(recent):
        out[HISTORY - len(recent) + i] = history_token(decision)
    return out


def failure_index(code: FailureCode | str | None) -> int:
    """The :data:`FAILURES` index of a failure code (0: none; an unknown code counts as ``other``)."""
    if code is None:
        return 0
    value = code.value if isinstance(code, FailureCode) else str(code)
    return FAILURES.index(value) if value in FAILURES else FAILURES.index(FailureCode.OTHER.value)


def outcome_tokens(history_length: int, outcomes: Sequence[FailureCode | str | None] | None) -> np.ndarray:
    """:data:`OUTCOMES` indices aligned with :func:`history_tokens` (left-padded): ``outcomes[i]``
    is how ``history[i]`` went (None: it worked); without ``outcomes`` every decision worked."""
    out = np.zeros(HISTORY, dtype=np.int64)
    n = min(history_length, HISTORY)
    known = list(outcomes)[-n:] if outcomes is not None else []
    known = [None] * (n - len(known)) + known
    for i, code in enumerate(known):
        out[HISTORY - n + i] = 1 if code is None else 1 + failure_index(code)
    return out


def subgoal_categories(subgoal: Subgoal | None) -> tuple[str | None, str | None]:
    """The two categories the model is told about: the one the subgoal's interaction aims at,
    and the receptacle when that is another one (a put aims at its receptacle)."""
    if subgoal is None:
        return None, None
    return subgoal.aimed_at, None if subgoal.action == "put" else subgoal.receptacle


def model_map_scale(points: PromptPoints) -> float:
    """Model-map pixels per shown-map pixel."""
    assert points.map_size is not None
    return MAP_SIDE / min(points.map_size)


def map_centre(points: PromptPoints) -> tuple[float, float]:
    """The agent's model-map pixel (the square's middle when the points do not say)."""
    s = model_map_scale(points)
    return (points.map_agent[0] * s, points.map_agent[1] * s) if points.map_agent else (MAP_SIDE / 2.0,) * 2


def map_square(map_image: np.ndarray) -> np.ndarray:
    """The map part of the shown ASM image (a square, the agent at its centre), legend cut off."""
    side = min(map_image.shape[:2])
    return map_image[:side, :side, :3]


def label_points(points: PromptPoints, category: str | None) -> np.ndarray:
    """Model-map pixels (x, y) of ``category``'s labels, [N, 2]."""
    if category is None or points.map_size is None:
        return np.zeros((0, 2), dtype=np.float32)
    s = model_map_scale(points)
    found = [(u * s, v * s) for c, u, v in points.map_labels if c == category]
    return np.asarray(found, dtype=np.float32).reshape(-1, 2)


def heat(points: np.ndarray) -> np.ndarray:
    """A [S, S] map with a Gaussian blob at each point (max 1)."""
    if len(points) == 0:
        return np.zeros((MAP_SIDE, MAP_SIDE), dtype=np.float32)
    axis = np.arange(MAP_SIDE, dtype=np.float32)
    dx = (axis[None, None, :] - points[:, 0, None, None]) ** 2
    dy = (axis[None, :, None] - points[:, 1, None, None]) ** 2
    return np.exp(-(dx + dy) / (2 * HEAT_SIGMA**2)).max(axis=0).astype(np.float32)


def _offset(origin: tuple[float, float], targets: np.ndarray) -> list[float]:
    """(dx, dy, distance, found) to the nearest of ``targets``, in map-square units (side = 2)."""
    if len(targets) == 0:
        return [0.0, 0.0, 0.0, 0.0]
    d = targets - np.asarray(origin, dtype=np.float32)
    i = int(np.argmin((d**2).sum(axis=1)))
    dx, dy = (d[i] * 2.0 / MAP_SIDE).tolist()
    return [dx, dy, math.hypot(dx, dy), 1.0]


def encode(
    view_image: np.ndarray | None,
    map_image: np.ndarray | None,
    points: PromptPoints,
    categories: Categories,
    subgoal: Subgoal | None,
    holding: str | None,
    history: Sequence[Decision],
    failure: FailureCode | str | None = None,
    outcomes: Sequence[FailureCode | str | None] | None = None,
    subgoals_left: int | None = None,
    visits: Visits | None = None,
    subgoal_decisions: int | None = None,
    search_decisions: int | None = None,
    memory: SubgoalMemory | None = None,
    sight: Sight | None = None,
) -> LiteInput:
    """Encode one decision step. ``view_image``/``map_image`` are the images the prompt shows
    (None when the prompt shows none); ``history`` holds the earlier decisions, oldest first;
    ``failure`` is why the last one failed and ``outcomes`` how each went (see :func:`outcome_tokens`;
    without them, the last decision's outcome is ``failure`` and every earlier one worked, which
    is what a planner knows from its inputs alone); ``subgoals_left`` how many subgoals follow this one
    (:attr:`~step_framework.types.PlannerInput.subgoals_left`); ``visits`` how many earlier
    decisions were taken near each marker and here (:mod:`step_plugins.data.visits`; None: none
    known, all zero); ``subgoal_decisions`` how many decisions were taken for the current subgoal
    before this one (:func:`subgoal_age`); ``search_decisions`` how many of them were taken while
    the subgoal's object was not known (None: it is known now; :func:`search_age`); ``memory``
    what was walked to and opened for the subgoal (None: nothing known, all zero); ``sight`` what
    the view shows by depth (:mod:`step_plugins.data.sight`; None: not measured, all zero)."""
    h, w = VIEW_HW
    if view_image is None:
        view = np.zeros((3, h, w), dtype=np.uint8)
    else:
        view = cv2.resize(np.ascontiguousarray(view_image[..., :3]), (w, h), interpolation=cv2.INTER_AREA).transpose(2, 0, 1)
    action = None if subgoal is None else subgoal.action
    target, receptacle = subgoal_categories(subgoal)
    markers = np.zeros((MAX_MARKERS, MARKER_FEATURES), dtype=np.float32)
    marker_ids = np.full(MAX_MARKERS, -1, dtype=np.int64)
    geometry = np.zeros(GLOBAL_FEATURES, dtype=np.float32)
    map_rgb = np.zeros((3, MAP_SIDE, MAP_SIDE), dtype=np.uint8)
    heats = np.zeros((2, MAP_SIDE, MAP_SIDE), dtype=np.float32)
    have_map = map_image is not None and points.map_size is not None
    target_pts = label_points(points, target) if have_map else np.zeros((0, 2), np.float32)
    recep_pts = label_points(points, receptacle) if have_map else np.zeros((0, 2), np.float32)
    if have_map:
        centre = map_centre(points)
        square = map_square(map_image)
        if square.strides[1:] != (3, 1):  # OpenCV reads strided rows, not strided pixels
            square = np.ascontiguousarray(square)
        map_rgb = cv2.resize(square, (MAP_SIDE, MAP_SIDE), interpolation=cv2.INTER_AREA).transpose(2, 0, 1)
        heats = np.stack([heat(target_pts), heat(recep_pts)])
        geometry[:] = _offset(centre, target_pts) + _offset(centre, recep_pts)
    label_cats = np.full(MAX_LABELS, -1, dtype=np.int64)
    label_uv = np.zeros((MAX_LABELS, 2), dtype=np.float32)
    if have_map:
        s = model_map_scale(points)
        for row, (category, u, v) in enumerate(points.map_labels[:MAX_LABELS]):
            label_cats[row] = categories.index(category)
            label_uv[row] = (u * s, v * s)
    ids = sorted(points.view_markers)[:MAX_MARKERS]
    near = np.zeros(MAX_MARKERS, dtype=np.float32)
    for row, marker_id in enumerate(ids):
        u, v = points.view_markers[marker_id]
        vw, vh = points.view_size or (1, 1)
        feats = [2 * u / vw - 1, 2 * v / vh - 1, 0.0, 0.0]
        offsets = [0.0] * 8
        if have_map and marker_id in points.map_markers:
            s = model_map_scale(points)
            mu, mv = points.map_markers[marker_id]
            here = (mu * s, mv * s)
            feats[2:] = [2 * here[0] / MAP_SIDE - 1, 2 * here[1] / MAP_SIDE - 1]
            offsets = _offset(here, target_pts) + _offset(here, recep_pts)
        markers[row] = feats + offsets
        marker_ids[row] = marker_id
        if visits is not None:
            near[row] = math.log1p(visits.markers.get(marker_id, 0))
    tokens = np.array([
        SUBGOAL_ACTIONS.index(action) if action in SUBGOAL_ACTIONS else 0,
        categories.index(target), categories.index(receptacle), int(bool(holding)),
    ], dtype=np.int64)
    if outcomes is None and failure is not None and history:
        outcomes = [None] * (len(history) - 1) + [failure]
    return LiteInput(view.astype(np.uint8), map_rgb.astype(np.uint8), heats, markers, marker_ids, geometry, tokens,
                     history_tokens(history), label_cats, label_uv, np.array([failure_index(failure)], dtype=np.int64),
                     outcome_tokens(len(history), outcomes), np.array([plan_position(subgoals_left)], dtype=np.int64), near,
                     np.array([math.log1p(visits.here) if visits is not None else 0.0], dtype=np.float32),
                     np.array([subgoal_age(subgoal_decisions)], dtype=np.int64),
                     np.array([search_age(search_decisions)], dtype=np.int64),
                     (memory or SubgoalMemory()).encode(categories),
                     np.array([camera_tilt(history, outcomes) + TILT_RANGE], dtype=np.int64),
                     sight_features(sight, target, receptacle))
