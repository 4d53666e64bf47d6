"""Pinhole camera maths shared by the renderer, the expert and the observation (no SAPIEN)."""

from __future__ import annotations

import math

import numpy as np


def intrinsics(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """3×3 K with square pixels and the principal point at the image centre, in the OpenCV
    convention that pixel *centres* sit at integer (u, v): cx = (W - 1) / 2 (SAPIEN's own matrix
    puts pixel corners at integers, cx = W / 2)."""
    fx = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    return np.array([[fx, 0.0, (width - 1) / 2], [0.0, fx, (height - 1) / 2], [0.0, 0.0, 1.0]])


def vfov_deg(width: int, height: int, hfov_deg: float) -> float:
    fx = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    return math.degrees(2 * math.atan((height / 2) / fx))


def camera_to_world(x: float, y: float, z: float, heading: float, pitch: float) -> np.ndarray:
    """4×4 OpenCV-convention camera-to-world matrix (x right, y down, z forward).

    ``heading`` is degrees CCW from world +x; ``pitch`` degrees downwards.
    """
    h, p = math.radians(heading), math.radians(pitch)
    forward = np.array([math.cos(p) * math.cos(h), math.cos(p) * math.sin(h), -math.sin(p)])
    up = np.array([math.sin(p) * math.cos(h), math.sin(p) * math.sin(h), math.cos(p)])
    left = np.array([-math.sin(h), math.cos(h), 0.0])
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = -left, -up, forward, (x, y, z)
    return m


def project(points: np.ndarray, k: np.ndarray, cam_to_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel (u, v) of world points (N×3) and their depth z along the optical axis."""
    world_to_cam = np.linalg.inv(cam_to_world)
    pc = points @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
    z = pc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = k[0, 0] * pc[:, 0] / z + k[0, 2]
        v = k[1, 1] * pc[:, 1] / z + k[1, 2]
    return np.stack([u, v], axis=1), z
