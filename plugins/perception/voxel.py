"""The ``voxel`` mapper: the persistent top-down semantic map M_t of the paper's eq. 3.

Each frame, every (``pixel_stride``-th) pixel with depth is back-projected with K and the
camera pose, binned into cubes of ``resolution_m`` in x, y and height, and projected along the
height: a cell is an *obstacle* when a point falls in the height band
[``obstacle_min_height_m``, camera height + ``obstacle_above_camera_m``] above the floor,
*explored* when any point falls in it, and carries category c when a point labelled c falls in
it at or below the band's top. Only the cells the frame hits are written (flat-index
assignment into the one persistent array); nothing is copied or rescanned per frame.

Channels: 0 obstacle, 1 explored, then one per non-structural category (``Floor``, ``Carpet``,
``Wall`` and ``Door`` get none: walls are obstacles, floor is explored free space).
The map is centred on the episode's first pose (``origin: start``, snapped to the cell grid)
or anchored at ``fixed_origin``.
"""

from __future__ import annotations

import math

import numpy as np

from step_framework.stages import BuildContext, StageBase
from step_framework.types import EpisodeSpec, Observation, Pose2D, Segmentation, SemanticMap

from .geometry import pixel_rays
from .params import VoxelParams
from .vocabulary import STRUCTURAL


class VoxelMapper(StageBase):
    """Back-projects RGB-D + segmentation into a (C+2)×H×W uint8 map, in place."""

    def __init__(self, params: VoxelParams, categories: tuple[str, ...] = ()) -> None:
        self.params = params
        self._fixed_categories = tuple(c for c in categories if c not in STRUCTURAL)
        self.map: SemanticMap | None = None
        self._rays_key: tuple | None = None
        self._rx = self._ry = np.zeros(0, dtype=np.float32)
        self._lut_key: tuple[str, ...] | None = None
        self._lut = np.zeros(1, dtype=np.int64)

    # -- episode life cycle ------------------------------------------------------------

    def reset(self, episode: EpisodeSpec | None = None) -> None:
        self.map = None

    def _new_map(self, pose: Pose2D, categories: tuple[str, ...]) -> SemanticMap:
        p = self.params
        rows, cols = p.shape
        res = p.resolution_m
        if p.origin == "fixed":
            origin = (float(p.fixed_origin[0]), float(p.fixed_origin[1]))
        else:
            origin = (
                round((pose.x - cols * res / 2) / res) * res,
                round((pose.y - rows * res / 2) / res) * res,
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

    def _channel_lut(self, seg_categories: tuple[str, ...], map_categories: tuple[str, ...]) -> np.ndarray:
        """Segmentation class index → map channel (−1: none); index −1 (unlabelled) → −1."""
        if seg_categories != self._lut_key:
            where = {c: i for i, c in enumerate(map_categories)}
            lut = np.full(len(seg_categories) + 1, -1, dtype=np.int64)
            for i, name in enumerate(seg_categories):
                if name in where:
                    lut[i] = 2 + where[name]
            self._lut, self._lut_key = lut, seg_categories
        return self._lut

    # -- the update --------------------------------------------------------------------

    def update(self, observation: Observation, segmentation: Segmentation | None) -> SemanticMap:
        p = self.params
        if self.map is None:
            categories = self._fixed_categories
            if not categories and segmentation is not None:
                categories = tuple(c for c in segmentation.categories if c not in STRUCTURAL)
                self._fixed_categories = categories
            self.map = self._new_map(observation.pose, categories)
        m = self.map
        rows, cols = p.shape
        res = p.resolution_m
        inv = 1.0 / res
        stride = p.pixel_stride

        rx, ry = self._rays(observation)
        depth = observation.depth[::stride, ::stride].ravel() if stride > 1 else observation.depth.ravel()
        c2w = np.asarray(observation.camera_to_world, dtype=np.float64)
        r, t = c2w[:3, :3], c2w[:3, 3]
        valid = (depth > 0) & (depth < p.max_depth_m)
        sel = np.flatnonzero(valid)
        d = depth[sel]
        rxs, rys = rx[sel], ry[sel]
        # world = t + d · R · (rx, ry, 1); cell coordinates directly, in float32
        fx = (d * (rxs * np.float32(r[0, 0] * inv) + rys * np.float32(r[0, 1] * inv) + np.float32(r[0, 2] * inv))
              + np.float32((t[0] - m.origin[0]) * inv))
        fy = (d * (rxs * np.float32(r[1, 0] * inv) + rys * np.float32(r[1, 1] * inv) + np.float32(r[1, 2] * inv))
              + np.float32((t[1] - m.origin[1]) * inv))
        fz = (d * (rxs * np.float32(r[2, 0] * inv) + rys * np.float32(r[2, 1] * inv) + np.float32(r[2, 2] * inv))
              + np.float32((t[2] - p.floor_z) * inv))
        inside = (fx >= 0) & (fx < cols) & (fy >= 0) & (fy < rows)
        keep = np.flatnonzero(inside)
        flat = fy[keep].astype(np.int64) * cols + fx[keep].astype(np.int64)
        hbin = np.floor(fz[keep])  # height bin of each point (cubes of res in height)

        plane = rows * cols
        cells = m.grid.reshape(-1)
        cells[plane * SemanticMap.EXPLORED + flat] = 1

        camera_height = t[2] - p.floor_z
        lo_bin = math.floor(p.obstacle_min_height_m * inv + 1e-6)
        hi_bin = math.floor((camera_height + p.obstacle_above_camera_m) * inv + 1e-6)
        band = (hbin >= lo_bin) & (hbin <= hi_bin)
        obstacle_cells = flat[band]
        if p.min_points > 1 and obstacle_cells.size:
            counts = np.bincount(obstacle_cells, minlength=plane)
            obstacle_cells = np.flatnonzero(counts >= p.min_points)
        cells[obstacle_cells] = 1  # channel 0 starts at offset 0

        if segmentation is not None and m.categories:
            lut = self._channel_lut(tuple(segmentation.categories), m.categories)
            cls = segmentation.class_ids[::stride, ::stride].ravel() if stride > 1 else segmentation.class_ids.ravel()
            channel = lut[cls[sel][keep]]
            labelled = (channel >= 0) & (hbin <= hi_bin)
            cells[channel[labelled] * plane + flat[labelled]] = 1

        pose = observation.pose
        m.agent_pose = pose
        if not m.trajectory or m.trajectory[-1] != (pose.x, pose.y):
            m.trajectory.append((pose.x, pose.y))
        row, col = m.world_to_cell(pose.x, pose.y)
        if m.visited is not None and 0 <= row < rows and 0 <= col < cols:
            m.visited[row, col] = True
        return m


def build(params: VoxelParams, context: BuildContext) -> VoxelMapper:
    categories = tuple(params.categories)
    env = context.stages.get("environment")
    if not categories and env is not None and hasattr(env, "categories"):
        categories = tuple(env.categories())
    return VoxelMapper(params, categories)
