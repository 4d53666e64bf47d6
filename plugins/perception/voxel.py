"""The ``voxel`` mapper: the persistent top-down semantic map M_t of the paper's eq. 3.

Each frame, every (``pixel_stride``-th) pixel with depth is back-projected with K and the
camera pose, binned into cubes of ``resolution_m`` in x, y and height, and projected along the
height: a cell is an *obstacle* when a point falls in the height band
[``obstacle_min_height_m``, camera height + ``obstacle_above_camera_m``] above the floor,
*explored* when any point falls in it, and carries category c when a point labelled c falls in
it at or below the band's top. With a segmentation, a point of any non-traversable category
below the band's top is an obstacle too, whatever its height (``segmented_obstacles``): the low
inside of a bathtub, a bin or a sink is not free floor. Only the cells the frame hits are written (flat-index
assignment into the one persistent array); nothing is copied or rescanned per frame.

Channels: 0 obstacle, 1 explored, then one per non-structural category (``Floor``, ``Carpet``,
``Wall`` and ``Door`` get none: walls are obstacles, floor is explored free space).
The map is centred on the episode's first pose (``origin: start``: that position, snapped to
the ``resolution_m`` lattice, is the centre of the middle cell) or anchored at ``fixed_origin``.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from step_framework.stages import BuildContext, StageBase
from step_framework.types import Episode, Observation, Pose2D, Segmentation, SemanticMap

from .geometry import pixel_rays
from .params import VoxelParams

#: Camera rotations whose pixel rays are kept (headings × pitches seen in an episode).
DIRECTIONS_KEPT = 32


class VoxelMapper(StageBase):
    """Back-projects RGB-D + segmentation into a (C+2)×H×W uint8 map, in place."""

    def __init__(
        self,
        params: VoxelParams,
        categories: tuple[str, ...] = (),
        structural: Collection[str] = (),
        traversable: Collection[str] = (),
    ) -> None:
        """``categories`` fixes the map's channels (else the first segmentation's); structural
        categories get no channel, and pixels of traversable ones are never obstacles."""
        self.params = params
        self.structural = frozenset(structural)
        self.traversable = frozenset(traversable)
        self._fixed_categories = tuple(c for c in categories if c not in self.structural)
        self.map: SemanticMap | None = None
        self._rays_key: tuple | None = None
        self._rx = self._ry = np.zeros(0, dtype=np.float32)
        self._directions_cache: dict[tuple, tuple[np.ndarray, ...]] = {}
        self._lut_key: tuple[str, ...] | None = None
        self._lut = np.zeros(1, dtype=np.int64)
        self._solid = np.zeros(1, dtype=bool)

    # -- episode life cycle ------------------------------------------------------------

    def reset(self, episode: Episode | None = None) -> None:
        self.map = None

    def _new_map(self, pose: Pose2D, categories: tuple[str, ...]) -> SemanticMap:
        p = self.params
        rows, cols = p.shape
        res = p.resolution_m
        if p.origin == "fixed":
            origin = (float(p.fixed_origin[0]), float(p.fixed_origin[1]))
        else:
            # the start position, snapped to the res lattice, is the centre of cell
            # (rows // 2, cols // 2): cell edges then sit half a cell off the lattice, so
            # lattice-aligned walls and furniture faces fall inside a cell, never on an edge
            origin = (
                round(pose.x / res) * res - (cols // 2 + 0.5) * res,
                round(pose.y / res) * res - (rows // 2 + 0.5) * res,
            )
        grid = np.zeros((len(categories) + 2, rows, cols), dtype=np.uint8)
        return SemanticMap(
            grid=grid,
            categories=categories,
            resolution=res,
            origin=origin,
            agent_pose=pose,
            trajectory=[],
            visited=np.zeros((rows, cols), dtype=bool),
            revision=0,
        )

    # -- helpers -----------------------------------------------------------------------

    def _rays(self, observation: Observation) -> tuple[np.ndarray, np.ndarray]:
        k = np.asarray(observation.intrinsics, dtype=np.float64)
        key = (k.tobytes(), observation.depth.shape, self.params.pixel_stride)
        if key != self._rays_key:
            h, w = observation.depth.shape
            rays = pixel_rays(k, h, w, self.params.pixel_stride)
            self._rx = np.ascontiguousarray(rays[:, 0])
            self._ry = np.ascontiguousarray(rays[:, 1])
            self._rays_key = key
        return self._rx, self._ry

    def _directions(self, rx: np.ndarray, ry: np.ndarray, r: np.ndarray, inv: float) -> tuple[np.ndarray, ...]:
        """Each pixel's ray R · (rx, ry, 1) in cells (float32), per world axis. The camera turns
        and tilts in fixed steps, so a few rotations recur all episode: they are kept."""
        key = (self._rays_key, r.tobytes(), inv)
        found = self._directions_cache.get(key)
        if found is None:
            found = tuple(rx * np.float32(r[i, 0] * inv) + ry * np.float32(r[i, 1] * inv) + np.float32(r[i, 2] * inv)
                          for i in range(3))
            if len(self._directions_cache) >= DIRECTIONS_KEPT:
                self._directions_cache.pop(next(iter(self._directions_cache)))
            self._directions_cache[key] = found
        return found

    def _luts(self, seg_categories: tuple[str, ...], map_categories: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Segmentation class index → map channel (−1: none) and → solid (not traversable);
        index −1 (unlabelled) maps to the last entry: no channel, not solid."""
        if seg_categories != self._lut_key:
            where = {c: i for i, c in enumerate(map_categories)}
            lut = np.full(len(seg_categories) + 1, -1, dtype=np.int64)
            solid = np.zeros(len(seg_categories) + 1, dtype=bool)
            for i, name in enumerate(seg_categories):
                if name in where:
                    lut[i] = 2 + where[name]
                solid[i] = name not in self.traversable
            self._lut, self._solid, self._lut_key = lut, solid, seg_categories
        return self._lut, self._solid

    @staticmethod
    def _fill_gaps(fx, fy, fz, cls, valid, width, segmentation, max_gap, stride):
        """Add points between vertically adjacent pixels of one horizontal surface.

        A far table top or floor seen at a grazing angle has image rows several cells apart;
        when two pixels, one above the other, lie within one height cell of each other (a
        horizontal surface), on the same instance when instance ids are known, and 1 to
        ``max_gap`` cells apart, the cells between them are sampled too (each new point takes
        the lower pixel's class).
        """
        # pixel i and the one below it, i + width, as shifted views (no gathers on the full image);
        # the other tests run on the few pairs the gap leaves (the same pairs, in the same order)
        gap = np.maximum(np.abs(fx[:-width] - fx[width:]), np.abs(fy[:-width] - fy[width:]))
        a = np.flatnonzero((gap > 1.0) & (gap <= max_gap))
        b = a + width
        ok = valid[a] & valid[b] & (np.abs(fz[a] - fz[b]) <= 1.0)
        if segmentation is not None and segmentation.instance_ids is not None:
            ids = segmentation.instance_ids
            ids = (ids[::stride, ::stride] if stride > 1 else ids).ravel()
            ok &= (ids[a] == ids[b]) & (ids[a] > 0)
        elif cls is not None:
            ok &= cls[a] == cls[b]
        a = a[ok]
        b, gap = a + width, gap[a]
        if a.size == 0:
            return fx, fy, fz, cls, valid
        count = np.ceil(gap).astype(np.int64) - 1  # new points per pair
        src = np.repeat(np.arange(a.size), count)
        starts = np.cumsum(count) - count
        frac = ((np.arange(src.size) - starts[src] + 1) / (count[src] + 1)).astype(np.float32)
        pa, pb = a[src], b[src]
        fx = np.concatenate([fx, fx[pa] + (fx[pb] - fx[pa]) * frac])
        fy = np.concatenate([fy, fy[pa] + (fy[pb] - fy[pa]) * frac])
        fz = np.concatenate([fz, fz[pa] + (fz[pb] - fz[pa]) * frac])
        if cls is not None:
            cls = np.concatenate([cls, cls[pb]])
        valid = np.concatenate([valid, np.ones(src.size, dtype=bool)])
        return fx, fy, fz, cls, valid

    @staticmethod
    def _held_pixels(observation: Observation, segmentation: Segmentation | None) -> np.ndarray | None:
        """Pixels of the object the agent carries: the segmentation's ``held`` mask when the
        segmenter gives one, else pixels of the held category within arm's reach (1 m). Never
        the simulator's instance ids: those are ground truth."""
        if observation.held_object is None:
            return None
        if segmentation is not None and segmentation.held is not None:
            return segmentation.held
        if segmentation is not None and observation.held_object in segmentation.categories:
            return segmentation.mask_of(observation.held_object) & (observation.depth < 1.0)
        return None

    # -- the update --------------------------------------------------------------------

    def update(self, observation: Observation, segmentation: Segmentation | None) -> SemanticMap:
        p = self.params
        if self.map is None:
            categories = self._fixed_categories
            if not categories and segmentation is not None:
                categories = tuple(c for c in segmentation.categories if c not in self.structural)
                self._fixed_categories = categories
            self.map = self._new_map(observation.pose, categories)
        m = self.map
        rows, cols = p.shape
        res = p.resolution_m
        inv = 1.0 / res
        stride = p.pixel_stride

        rx, ry = self._rays(observation)
        depth = observation.depth[::stride, ::stride] if stride > 1 else observation.depth
        width = depth.shape[1]
        depth = depth.ravel()
        c2w = np.asarray(observation.camera_to_world, dtype=np.float64)
        r, t = c2w[:3, :3], c2w[:3, 3]
        valid = (depth > 0) & (depth < p.max_depth_m)
        held = self._held_pixels(observation, segmentation)
        if held is not None:  # the carried object moves with the camera: it is not an obstacle
            valid &= ~(held[::stride, ::stride].ravel() if stride > 1 else held.ravel())
        # world = t + d · R · (rx, ry, 1), as cell coordinates directly (float32); invalid
        # pixels get meaningless coordinates and are masked out by ``valid`` below
        dx, dy, dz = self._directions(rx, ry, r, inv)
        d = depth
        fx = d * dx + np.float32((t[0] - m.origin[0]) * inv)
        fy = d * dy + np.float32((t[1] - m.origin[1]) * inv)
        fz = d * dz + np.float32((t[2] - p.floor_z) * inv)
        cls = None
        if segmentation is not None:
            cls = segmentation.class_ids[::stride, ::stride].ravel() if stride > 1 else segmentation.class_ids.ravel()
        if p.fill_gaps_m > 0:
            fx, fy, fz, cls, valid = self._fill_gaps(
                fx, fy, fz, cls, valid, width, segmentation, p.fill_gaps_m * inv, stride)
        inside = valid & (fx >= 0) & (fx < cols) & (fy >= 0) & (fy < rows)
        keep = np.flatnonzero(inside)
        # the cell of every point in int32 (float32 to int32 is the fast cast), then the kept
        # points' (truncation is the floor there: 0 <= fx < cols); the others' values are unused
        with np.errstate(invalid="ignore"):
            every = fy.astype(np.int32)
            every *= np.int32(cols)
            every += fx.astype(np.int32)
        flat = every[keep].astype(np.intp)  # indexes the map: intp once, not per use
        height = fz[keep]  # in cells: point k lies in height bin floor(height[k])

        plane = rows * cols
        cells = m.grid.reshape(-1)
        # every write sets a 0/1 cell to 1: the grid changed iff a count of set cells grew (two
        # planes, counted before and after) or a category cell about to be set was 0
        explored, obstacle = m.grid[SemanticMap.EXPLORED], m.grid[SemanticMap.OBSTACLE]
        set_before = np.count_nonzero(explored) + np.count_nonzero(obstacle)
        explored.reshape(-1)[flat] = 1

        camera_height = t[2] - p.floor_z
        lo_bin = math.floor(p.obstacle_min_height_m * inv + 1e-6)
        hi_bin = math.floor((camera_height + p.obstacle_above_camera_m) * inv + 1e-6)
        below_top = height < hi_bin + 1  # bin ≤ hi_bin
        band = (height >= lo_bin) & below_top
        if cls is not None:
            lut, solid = self._luts(tuple(segmentation.categories), m.categories)
            cls = cls[keep]
            if p.segmented_obstacles:  # take(mode="wrap"): index -1 is the last entry, as with [] but faster
                band |= np.take(solid, cls, mode="wrap") & below_top
        obstacle_cells = flat[band]
        if p.min_points > 1 and obstacle_cells.size:
            counts = np.bincount(obstacle_cells, minlength=plane)
            obstacle_cells = np.flatnonzero(counts >= p.min_points)
        cells[obstacle_cells] = 1  # channel 0 starts at offset 0
        changed = np.count_nonzero(explored) + np.count_nonzero(obstacle) != set_before

        if cls is not None and m.categories:
            channel = np.take(lut, cls, mode="wrap")
            labelled = (channel >= 0) & below_top
            category_cells = channel[labelled] * plane + flat[labelled]
            changed = changed or not cells[category_cells].all()
            cells[category_cells] = 1
        if changed:
            m.revision = (m.revision or 0) + 1

        pose = observation.pose
        m.agent_pose = pose
        if not m.trajectory or m.trajectory[-1] != (pose.x, pose.y):
            m.trajectory.append((pose.x, pose.y))
        row, col = m.world_to_cell(pose.x, pose.y)
        if m.visited is not None and 0 <= row < rows and 0 <= col < cols:
            m.visited[row, col] = True
        return m


def build(params: VoxelParams, context: BuildContext) -> VoxelMapper:
    vocabulary = context.vocabulary()
    if vocabulary is None:
        return VoxelMapper(params, tuple(params.categories))
    return VoxelMapper(
        params, tuple(params.categories) or vocabulary.categories, vocabulary.structural, vocabulary.traversable
    )
