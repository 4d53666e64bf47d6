"""The ``som`` marker prompter: Egocentric Traversability Grounding (the paper's eq. 2).

The ground grid ``(n·s, m·s, floor)`` is laid out in the agent's floor frame (n ≥ 1 forward,
m to the left, |m·s| ≤ ``max_lateral_m``), placed in the world with ``observation.pose`` and
projected with ``λ u = K T_c⁻¹ P``. A point is kept when it lands inside the image, every
pixel within ``clearance_px`` of it is traversable (without a segmentation: when the observed
depth matches the floor there), it is not occluded (the observed depth at its pixel is not
shorter than its own by more than the tolerance), and, with ``overhead_check``, the column
above it up to the camera shows no surface (the floor seen under a table is not a place to
walk to). Points are then thinned to ``min_spacing_px`` greedily in id order.

Numbering: ids start at 1, ordered by depth index n (nearest row first), then left to right
in the image (m from the largest to the smallest). Each mark is a filled white disc with a
dark rim and the id in black, its radius ``width / 40`` pixels by default.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from step_framework.stages import BuildContext, StageBase
from step_framework.types import Marker, MarkerSet, Observation, Segmentation

from .geometry import egocentric_to_world, project_points
from .params import SomParams


class SomPrompter(StageBase):
    """Numbered traversable ground points drawn on the view."""

    def __init__(self, params: SomParams) -> None:
        self.params = params
        p = params
        n_max = max(1, int(math.floor(p.max_forward_m / p.step_m + 1e-9)))
        m_max = int(math.floor(p.max_lateral_m / p.step_m + 1e-9))
        n, m = np.meshgrid(np.arange(1, n_max + 1), np.arange(m_max, -m_max - 1, -1), indexing="ij")
        self._n = n.ravel()  # already in id order: n ascending, then m descending (left → right)
        self._m = m.ravel()

    def candidates(self, observation: Observation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points (N, 3), their pixels (N, 2) and camera depths (N,) of the whole grid."""
        p = self.params
        x, y = egocentric_to_world(observation.pose, self._n * p.step_m, self._m * p.step_m)
        world = np.stack([x, y, np.full(x.shape, p.floor_z)], axis=1)
        pixels, z = project_points(world, observation.intrinsics, observation.camera_to_world)
        return world, pixels, z

    def select(
        self, observation: Observation, segmentation: Segmentation | None
    ) -> tuple[list[int], np.ndarray, np.ndarray]:
        """Grid indices of the markers kept (in id order), with the grid's world points and pixels."""
        p = self.params
        h, w = observation.depth.shape
        world, pixels, z = self.candidates(observation)
        front = z > 1e-6
        safe = np.where(front[:, None] & np.isfinite(pixels), np.clip(pixels, -1e6, 1e6), -1.0)
        ui, vi = np.rint(safe[:, 0]).astype(np.int64), np.rint(safe[:, 1]).astype(np.int64)
        c = p.clearance_px
        ok = front & (ui >= c) & (ui < w - c) & (vi >= c) & (vi < h - c)
        idx = np.flatnonzero(ok)
        ui, vi, zc = ui[idx], vi[idx], z[idx]
        observed = observation.depth[vi, ui]
        tolerance = p.depth_tolerance_m + 0.05 * zc
        visible = (observed > 0) & (observed >= zc - tolerance)
        if segmentation is not None:
            trav = segmentation.traversable
            if c > 0:
                k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * c + 1, 2 * c + 1))
                trav = cv2.erode(trav.view(np.uint8), k, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
            walkable = trav[vi, ui]
        else:
            walkable = np.abs(observed - zc) <= tolerance
        idx = idx[visible & walkable]
        if p.overhead_check and idx.size:
            idx = idx[self._free_above(observation, world[idx])]
        return self._thin(pixels[idx], idx, self._spacing(w)), world, pixels

    def _free_above(self, observation: Observation, ground: np.ndarray) -> np.ndarray:
        """Whether the column above each ground point, up to the camera height, is empty.

        The column from 0.1 m above the point to the camera height is projected into the image;
        the observed surfaces at 32 pixels along that segment are back-projected, and one lying
        within ``overhead_radius_m`` of the column (horizontally) and inside its height range
        means the column is occupied: a table top above floor seen under it, or furniture or a
        wall too close to the point for the agent to stand there.
        """
        p = self.params
        h, w = observation.depth.shape
        c2w = np.asarray(observation.camera_to_world, dtype=np.float64)
        top = float(c2w[2, 3])
        n, k = len(ground), 32
        ends = np.concatenate([ground, ground])
        ends[:n, 2] = p.floor_z + 0.1
        ends[n:, 2] = top
        pix, z = project_points(ends, observation.intrinsics, c2w)
        pix = np.where((z > 1e-6)[:, None] & np.isfinite(pix), np.clip(pix, -1e4, 1e4), np.nan)
        t = np.linspace(0.0, 1.0, k)
        seg = pix[:n, None, :] + (pix[n:, None, :] - pix[:n, None, :]) * t[None, :, None]  # n × k × 2
        seg = seg.reshape(-1, 2)
        inside = np.isfinite(seg).all(axis=1)
        inside[inside] = (seg[inside, 0] > -0.5) & (seg[inside, 0] < w - 0.5) & (seg[inside, 1] > -0.5) & (
            seg[inside, 1] < h - 0.5)
        u = np.rint(np.where(inside, seg[:, 0], 0)).astype(np.int64)
        v = np.rint(np.where(inside, seg[:, 1], 0)).astype(np.int64)
        d = np.where(inside, observation.depth[v, u], 0.0).astype(np.float64)
        rays = np.stack([u, v, np.ones_like(u)], axis=1) @ np.linalg.inv(observation.intrinsics).T
        points = (rays * d[:, None]) @ c2w[:3, :3].T + c2w[:3, 3]
        centre = np.repeat(ground[:, :2], k, axis=0)
        near = np.hypot(points[:, 0] - centre[:, 0], points[:, 1] - centre[:, 1]) <= p.overhead_radius_m
        in_height = (points[:, 2] >= p.floor_z + 0.1) & (points[:, 2] <= top)
        blocked = inside & (d > 0) & near & in_height
        return ~blocked.reshape(n, k).any(axis=1)

    def _thin(self, pixels: np.ndarray, idx: np.ndarray, spacing: float) -> list[int]:
        """Greedy thinning in id order: drop a point closer than ``spacing`` to a kept one."""
        kept: list[int] = []
        if spacing <= 0:
            return [int(i) for i in idx[: self.params.max_markers]]
        buckets: dict[tuple[int, int], list[tuple[float, float]]] = {}
        s2 = spacing * spacing
        for (u, v), i in zip(pixels.tolist(), idx.tolist()):
            bu, bv = int(u // spacing), int(v // spacing)
            clash = False
            for du in (-1, 0, 1):
                for dv in (-1, 0, 1):
                    for (ku, kv) in buckets.get((bu + du, bv + dv), ()):
                        if (ku - u) ** 2 + (kv - v) ** 2 < s2:
                            clash = True
                            break
                    if clash:
                        break
                if clash:
                    break
            if clash:
                continue
            buckets.setdefault((bu, bv), []).append((u, v))
            kept.append(i)
            if len(kept) >= self.params.max_markers:
                break
        return kept

    def _radius(self, width: int) -> int:
        return self.params.marker_radius_px or max(7, int(round(width / 40)))

    def _spacing(self, width: int) -> float:
        if self.params.min_spacing_px is not None:
            return float(self.params.min_spacing_px)
        return 2.4 * self._radius(width)

    def prompt(self, observation: Observation, segmentation: Segmentation | None) -> MarkerSet:
        kept, world, pixels = self.select(observation, segmentation)
        markers: dict[int, Marker] = {}
        for marker_id, i in enumerate(kept, start=1):
            markers[marker_id] = Marker(
                marker_id=marker_id,
                pixel=(float(pixels[i, 0]), float(pixels[i, 1])),
                world=(float(world[i, 0]), float(world[i, 1]), float(world[i, 2])),
                grid_index=(int(self._n[i]), int(self._m[i])),
            )
        image = draw_markers(observation.rgb, markers, self._radius(observation.width))
        return MarkerSet(image=image, markers=markers)


def draw_markers(rgb: np.ndarray, markers: dict[int, Marker], radius: int) -> np.ndarray:
    """A copy of ``rgb`` with each marker drawn as a numbered disc (legible at any size)."""
    image = np.ascontiguousarray(rgb[..., :3], dtype=np.uint8).copy()
    if not markers:
        return image
    font = cv2.FONT_HERSHEY_SIMPLEX
    thickness = max(1, radius // 8)
    # the widest id ("88", or "888" past 99) spans about 1.5 radii
    widest = "8" * max(2, len(str(max(markers))))
    (tw, _), _ = cv2.getTextSize(widest, font, 1.0, thickness)
    scale = 1.5 * radius / max(tw, 1)
    rim = max(1, radius // 6)
    for marker_id, marker in markers.items():
        u, v = int(round(marker.pixel[0])), int(round(marker.pixel[1]))
        cv2.circle(image, (u, v), radius, (255, 255, 255), -1, cv2.LINE_AA)
        cv2.circle(image, (u, v), radius, (20, 20, 20), rim, cv2.LINE_AA)
        text = str(marker_id)
        (w, h), _ = cv2.getTextSize(text, font, scale, thickness)
        cv2.putText(image, text, (u - w // 2, v + h // 2), font, scale, (0, 0, 0), thickness, cv2.LINE_AA)
    return image


def build(params: SomParams, context: BuildContext) -> SomPrompter:
    return SomPrompter(params)
