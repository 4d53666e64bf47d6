"""What the heuristic planner reads off its inputs: visible categories, targets, frontiers.

Everything here is derived from the planner input only — the segmentation and depth of the
view, the markers, the Annotated Semantic Map's labels and the semantic map — never from the
simulator's state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from step_framework.types import Marker, Observation, PlannerInput, RenderedMap, Segmentation, SemanticMap

_MAX_POINTS = 400
#: Floor "clear" this far when nothing blocks the centre strip of the view (m).
NOTHING_AHEAD_M = 3.0
#: Near percentile of the blocking pixels' depth taken as the obstacle's distance.
OBSTACLE_PERCENTILE = 5


@dataclass(frozen=True)
class Sighting:
    """A category seen in the current view."""

    category: str
    pixels: int
    depth_m: float  # near percentile of camera depth over its pixels (inf if no depth)
    range_m: float  # near percentile of the straight camera-to-surface distance (reach)
    world: tuple[float, float] | None  # median floor position of its pixels
    distance_m: float  # horizontal distance from the agent to its nearest visible part
    bearing_deg: float  # relative to the heading, positive = to the left
    pixel: tuple[int, int]  # (u, v) of its median pixel


@dataclass(frozen=True)
class MapTarget:
    """A category on the map: its nearest cell to the agent."""

    category: str
    world: tuple[float, float]
    distance_m: float
    bearing_deg: float
    label_pixel: tuple[float, float] | None  # where the rendered map labels it, if it does


def relative_bearing(pose_x: float, pose_y: float, heading_deg: float, x: float, y: float) -> float:
    """Bearing of (x, y) seen from the agent, degrees in (-180, 180], positive = left."""
    angle = math.degrees(math.atan2(y - pose_y, x - pose_x)) - heading_deg
    angle = (angle + 180.0) % 360.0 - 180.0
    return 180.0 if angle == -180.0 else angle


def direction_words(bearing_deg: float) -> str:
    """'ahead', 'ahead-left', 'left', 'behind-left', 'behind', ... for a relative bearing."""
    names = ["ahead", "ahead-left", "left", "behind-left", "behind", "behind-right", "right", "ahead-right"]
    return names[int(((bearing_deg % 360.0) + 22.5) // 45.0) % 8]


def visible_categories(segmentation: Segmentation) -> dict[str, int]:
    """Pixel count of every labelled category in the view, largest first."""
    ids = segmentation.class_ids.ravel()
    ids = ids[ids >= 0]
    counts = np.bincount(ids, minlength=len(segmentation.categories)) if ids.size else np.zeros(0, int)
    pairs = [(segmentation.categories[i], int(n)) for i, n in enumerate(counts) if n > 0]
    return dict(sorted(pairs, key=lambda p: -p[1]))


def _back_project(observation: Observation, us: np.ndarray, vs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame and world points (N, 3) of pixels with valid depth (subsampled)."""
    depth = observation.depth[vs, us]
    valid = depth > 0
    us, vs, depth = us[valid], vs[valid], depth[valid]
    if us.size > _MAX_POINTS:
        pick = np.linspace(0, us.size - 1, _MAX_POINTS).astype(int)
        us, vs, depth = us[pick], vs[pick], depth[pick]
    k = np.asarray(observation.intrinsics, dtype=np.float64)
    cam = np.stack([(us - k[0, 2]) / k[0, 0] * depth, (vs - k[1, 2]) / k[1, 1] * depth, depth], axis=1)
    t = np.asarray(observation.camera_to_world, dtype=np.float64)
    return cam, cam @ t[:3, :3].T + t[:3, 3]


def sight(
    observation: Observation,
    segmentation: Segmentation,
    category: str,
    min_pixels: int = 1,
    avoid: list[tuple[float, float]] | None = None,
    avoid_radius_m: float = 0.5,
) -> Sighting | None:
    """Where the nearest instance of ``category`` is in the view (None if not visible).

    Instances whose middle lies within ``avoid_radius_m`` of an ``avoid`` point (e.g. one the
    agent just put there) are skipped; so are instances under ``min_pixels`` when there are
    others. ``pixels`` counts the chosen instance (the whole category without instance ids);
    ``pixel`` is one of its own pixels, the one nearest its median.
    """
    mask = segmentation.mask_of(category)
    if not mask.any():
        return None
    ids = segmentation.instance_ids
    if ids is not None:
        values, counts = np.unique(ids[mask], return_counts=True)
        groups = [(mask & (ids == v), int(n)) for v, n in zip(values, counts) if v > 0]
        groups = [g for g in groups if g[1] >= min_pixels] or groups
    else:
        groups = [(mask, int(mask.sum()))]
    best: tuple[float, Sighting] | None = None
    pose = observation.pose
    for group, count in groups:
        vs, us = np.nonzero(group)
        mu, mv = np.median(us), np.median(vs)
        i = int(np.argmin((us - mu) ** 2 + (vs - mv) ** 2))
        pixel = (int(us[i]), int(vs[i]))
        cam, world = _back_project(observation, us, vs)
        if not len(cam):
            candidate = Sighting(category, count, math.inf, math.inf, None, math.inf, 0.0, pixel)
            near = math.inf
        else:
            wx, wy = float(np.median(world[:, 0])), float(np.median(world[:, 1]))
            if avoid and any(math.hypot(wx - ax, wy - ay) < avoid_radius_m for ax, ay in avoid):
                continue
            horizontal = np.hypot(world[:, 0] - pose.x, world[:, 1] - pose.y)
            near = float(np.percentile(np.linalg.norm(cam, axis=1), 10))
            candidate = Sighting(
                category,
                count,
                float(np.percentile(cam[:, 2], 10)),
                near,
                (wx, wy),
                float(np.percentile(horizontal, 10)),
                relative_bearing(pose.x, pose.y, pose.heading_deg, wx, wy),
                pixel,
            )
        if best is None or near < best[0]:
            best = (near, candidate)
    return best[1] if best else None


def locate_on_map(
    semantic_map: SemanticMap,
    rendered: RenderedMap | None,
    category: str,
    observation: Observation,
    avoid: list[tuple[float, float]] | None = None,
    avoid_radius_m: float = 0.5,
) -> MapTarget | None:
    """The mapped cell of ``category`` nearest to the agent, away from ``avoid`` points (None if
    it is not mapped)."""
    channel = semantic_map.category_channel(category)
    if channel is None:
        return None
    rows, cols = np.nonzero(channel)
    if rows.size == 0:
        return None
    pose = observation.pose
    xs = semantic_map.origin[0] + (cols + 0.5) * semantic_map.resolution
    ys = semantic_map.origin[1] + (rows + 0.5) * semantic_map.resolution
    keep = np.ones(xs.shape, dtype=bool)
    for ax, ay in avoid or ():
        keep &= np.hypot(xs - ax, ys - ay) >= avoid_radius_m
    if not keep.any():
        return None
    xs, ys = xs[keep], ys[keep]
    d = np.hypot(xs - pose.x, ys - pose.y)
    i = int(np.argmin(d))
    label = None
    if rendered is not None:
        for lab in rendered.labels:
            if lab.category == category:
                label = lab.label_pixel
                break
    return MapTarget(
        category,
        (float(xs[i]), float(ys[i])),
        float(d[i]),
        relative_bearing(pose.x, pose.y, pose.heading_deg, float(xs[i]), float(ys[i])),
        label,
    )


def unexplored_near(semantic_map: SemanticMap, x: float, y: float, radius_m: float) -> int:
    """Unexplored cells within ``radius_m`` of (x, y)."""
    r = int(math.ceil(radius_m / semantic_map.resolution))
    row, col = semantic_map.world_to_cell(x, y)
    h, w = semantic_map.explored.shape
    r0, r1, c0, c1 = max(row - r, 0), min(row + r + 1, h), max(col - r, 0), min(col + r + 1, w)
    if r0 >= r1 or c0 >= c1:
        return (2 * r + 1) ** 2  # off the map: all unknown
    window = np.asarray(semantic_map.explored[r0:r1, c0:c1]) == 0
    rr, cc = np.ogrid[r0 - row : r1 - row, c0 - col : c1 - col]
    return int((window & (rr * rr + cc * cc <= r * r)).sum())


def frontier_cells(semantic_map: SemanticMap) -> np.ndarray:
    """(N, 2) world points of explored free cells next to unexplored ones."""
    explored = np.asarray(semantic_map.explored).astype(np.uint8)
    free = explored.astype(bool) & ~np.asarray(semantic_map.obstacle).astype(bool)
    unknown_near = cv2.dilate((explored == 0).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    rows, cols = np.nonzero(free & unknown_near)
    if rows.size > 2000:
        pick = np.linspace(0, rows.size - 1, 2000).astype(int)
        rows, cols = rows[pick], cols[pick]
    xs = semantic_map.origin[0] + (cols + 0.5) * semantic_map.resolution
    ys = semantic_map.origin[1] + (rows + 0.5) * semantic_map.resolution
    return np.stack([xs, ys], axis=1)


def marker_xy(marker: Marker) -> tuple[float, float]:
    return float(marker.world[0]), float(marker.world[1])


def instances_on_map(semantic_map: SemanticMap, category: str, x: float, y: float) -> list[tuple[tuple[float, float], float]]:
    """Each connected region of ``category`` on the map: its cell nearest to (x, y) and the distance."""
    channel = semantic_map.category_channel(category)
    if channel is None or not channel.any():
        return []
    mask = np.asarray(channel).astype(np.uint8)
    count, labels = cv2.connectedComponents(mask, connectivity=8)
    # the category's cells once, row by row (as np.nonzero orders them), and the region of each
    points = cv2.findNonZero(mask).reshape(-1, 2).astype(np.intp)
    all_rows, all_cols = points[:, 1], points[:, 0]
    region = labels[all_rows, all_cols]
    out = []
    for label in range(1, count):
        mine = region == label
        rows, cols = all_rows[mine], all_cols[mine]
        xs = semantic_map.origin[0] + (cols + 0.5) * semantic_map.resolution
        ys = semantic_map.origin[1] + (rows + 0.5) * semantic_map.resolution
        d = np.hypot(xs - x, ys - y)
        i = int(np.argmin(d))
        out.append(((float(xs[i]), float(ys[i])), float(d[i])))
    return sorted(out, key=lambda item: item[1])


def clear_ahead(inp: PlannerInput) -> float:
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
        return NOTHING_AHEAD_M
    pitch = math.radians(inp.observation.camera_pitch_deg)
    return float(np.percentile(values, OBSTACLE_PERCENTILE)) * math.cos(pitch)
