"""A tiny analytic RGB-D world for tests, check scripts and examples without a simulator.

A scene is a floor plane at z = 0 plus axis-aligned boxes (walls, furniture, objects, a carpet
as a thin box). :func:`render` ray-casts it exactly through a pinhole camera and returns a
framework :class:`~step_framework.types.Observation` with depth, instance ids and their
categories, so every perception stage can be checked against known geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from step_framework.types import Observation, Pose2D
from step_framework.vocabulary import Vocabulary

from .geometry import camera_pose, intrinsics_from_fov, pixel_rays

FLOOR_ID = 1


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[lo, hi]`` (world metres) with an instance id and category."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    instance_id: int
    category: str


@dataclass
class Scene:
    """Floor (instance :data:`FLOOR_ID`, category ``Floor``) plus boxes."""

    boxes: list[Box] = field(default_factory=list)

    def add(self, lo: tuple[float, float, float], hi: tuple[float, float, float], category: str) -> int:
        instance_id = max([FLOOR_ID] + [b.instance_id for b in self.boxes]) + 1
        self.boxes.append(Box(lo, hi, instance_id, category))
        return instance_id

    def categories(self) -> dict[int, str]:
        names = {FLOOR_ID: "Floor"}
        names.update({b.instance_id: b.category for b in self.boxes})
        return names

    def occupancy(
        self, resolution: float, origin: tuple[float, float], shape: tuple[int, int], band: tuple[float, float]
    ) -> np.ndarray:
        """Cells (row = y, col = x) that a box reaching into the height band overlaps."""
        rows, cols = shape
        x0 = origin[0] + np.arange(cols) * resolution
        y0 = origin[1] + np.arange(rows) * resolution
        out = np.zeros(shape, dtype=bool)
        for b in self.boxes:
            if b.hi[2] < band[0] or b.lo[2] > band[1]:
                continue
            in_x = (x0 < b.hi[0]) & (x0 + resolution > b.lo[0])
            in_y = (y0 < b.hi[1]) & (y0 + resolution > b.lo[1])
            out |= in_y[:, None] & in_x[None, :]
        return out


def room(size: float = 6.0, wall: float = 0.1, height: float = 2.5) -> Scene:
    """A square room centred on the origin with four walls, ``size`` metres inside."""
    scene = Scene()
    h, w = size / 2, wall
    scene.add((-h - w, -h - w, 0.0), (h + w, -h, height), "Wall")
    scene.add((-h - w, h, 0.0), (h + w, h + w, height), "Wall")
    scene.add((-h - w, -h, 0.0), (-h, h, height), "Wall")
    scene.add((h, -h, 0.0), (h + w, h, height), "Wall")
    return scene


def _palette(instance_id: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(7)
    colours = rng.integers(40, 230, size=(max(int(instance_id.max()), FLOOR_ID) + 1, 3), dtype=np.uint8)
    colours[0] = 0
    colours[FLOOR_ID] = (170, 150, 120)
    return colours[instance_id]


def render(
    scene: Scene,
    pose: Pose2D,
    width: int = 320,
    height: int = 240,
    hfov_deg: float = 90.0,
    camera_height: float = 1.5,
    pitch_down_deg: float = 30.0,
    max_depth: float = 10.0,
) -> Observation:
    """Ray-cast ``scene`` from a camera at ``pose`` (exact depth, ids and a flat-colour RGB)."""
    k = intrinsics_from_fov(width, height, hfov_deg)
    c2w = camera_pose(pose.x, pose.y, pose.heading_deg, camera_height, pitch_down_deg)
    rays_cam = pixel_rays(k, height, width).astype(np.float64)
    dirs = rays_cam @ c2w[:3, :3].T  # world direction per unit camera depth
    origin = c2w[:3, 3]
    n = dirs.shape[0]
    best_t = np.full(n, np.inf)
    best_id = np.zeros(n, dtype=np.int32)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = -origin[2] / dirs[:, 2]
    hit = (t_floor > 0) & np.isfinite(t_floor)
    best_t[hit] = t_floor[hit]
    best_id[hit] = FLOOR_ID
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dirs
    for b in scene.boxes:
        lo, hi = np.asarray(b.lo), np.asarray(b.hi)
        with np.errstate(invalid="ignore"):
            t1 = (lo - origin) * inv
            t2 = (hi - origin) * inv
        tmin = np.nanmax(np.minimum(t1, t2), axis=1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (tmax >= tmin) & (tmax > 0)
        t = np.where(tmin > 0, tmin, tmax)
        closer = hit & (t < best_t)
        best_t[closer] = t[closer]
        best_id[closer] = b.instance_id
    # t is the distance in units of camera depth, because rays were built with z_cam = 1.
    depth = np.where(np.isfinite(best_t) & (best_t <= max_depth), best_t, 0.0).astype(np.float32)
    ids = np.where(depth > 0, best_id, 0).astype(np.int32)
    depth = depth.reshape(height, width)
    ids = ids.reshape(height, width)
    return Observation(
        rgb=_palette(ids),
        depth=depth,
        intrinsics=k,
        camera_to_world=c2w,
        pose=pose,
        instance_ids=ids,
        instance_categories={i: c for i, c in scene.categories().items() if i in set(np.unique(ids).tolist())},
        camera_pitch_deg=pitch_down_deg,
    )


def turn_poses(x: float = 0.0, y: float = 0.0, steps: int = 4, start_deg: float = 0.0) -> list[Pose2D]:
    """Poses of a full turn on the spot in ``steps`` equal rotations."""
    return [Pose2D(x, y, (start_deg + i * 360.0 / steps) % 360.0) for i in range(steps)]


def distance(a: Pose2D, b: Pose2D) -> float:
    return math.hypot(a.x - b.x, a.y - b.y)


#: The vocabulary of :func:`kitchen` (structure first, then receptacles and objects).
KITCHEN_CATEGORIES: tuple[str, ...] = (
    "Floor", "Carpet", "Wall", "DiningTable", "CounterTop", "Apple", "Bread", "Fridge", "Mug", "Chair",
)
#: What the synthetic kitchen's categories afford (its own small world, not the benchmark's).
KITCHEN_VOCABULARY = Vocabulary(
    KITCHEN_CATEGORIES,
    structural=frozenset({"Floor", "Carpet", "Wall"}),
    traversable=frozenset({"Floor", "Carpet"}),
    pickupable=frozenset({"Apple", "Bread", "Mug"}),
    receptacles=frozenset({"DiningTable", "CounterTop", "Fridge", "Mug"}),
    openable=frozenset({"Fridge"}),
    large=frozenset({"Floor", "Carpet", "Wall", "DiningTable", "CounterTop", "Fridge", "Chair"}),
)


def kitchen() -> Scene:
    """A 6 m room with a table (an apple on it), a counter (bread on it), a fridge, a chair
    and a carpet; the categories are :data:`KITCHEN_CATEGORIES`."""
    scene = room(6.0)
    scene.add((1.0, -0.5, 0.0), (1.6, 0.5, 0.9), "DiningTable")
    scene.add((1.2, -0.1, 0.9), (1.3, 0.0, 1.0), "Apple")
    scene.add((-2.9, -2.0, 0.0), (-2.3, 2.0, 0.9), "CounterTop")
    scene.add((-2.8, 1.0, 0.9), (-2.6, 1.2, 1.2), "Bread")
    scene.add((0.0, 2.3, 0.0), (0.8, 2.9, 1.8), "Fridge")
    scene.add((1.0, -2.0, 0.0), (1.5, -1.5, 0.8), "Chair")
    scene.add((-1.0, -1.0, 0.0), (0.5, 0.5, 0.005), "Carpet")
    return scene
