"""Pinhole-camera and floor-frame geometry shared by the perception stages.

Conventions (the framework's): world metres with z up; cameras in the OpenCV convention
(x right, y down, z forward); pixel coordinates ``(u, v)`` = (column, row) with pixel centres
at integer values, so ``K @ [X, Y, Z]`` divided by ``Z`` lands on the pixel it is drawn in.
"""

from __future__ import annotations

import math

import numpy as np

from step_framework.types import Pose2D


def pixel_rays(intrinsics: np.ndarray, height: int, width: int, stride: int = 1) -> np.ndarray:
    """Camera-frame rays ``K⁻¹ [u, v, 1]`` of every ``stride``-th pixel, shape (h·w, 3), float32.

    Scaling a ray by the pixel's depth (its camera z) gives the camera-frame point.
    """
    k_inv = np.linalg.inv(np.asarray(intrinsics, dtype=np.float64))
    us = np.arange(0, width, stride, dtype=np.float64)
    vs = np.arange(0, height, stride, dtype=np.float64)
    uu, vv = np.meshgrid(us, vs)
    pixels = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)], axis=1)
    return (pixels @ k_inv.T).astype(np.float32)


def project_points(
    points_world: np.ndarray, intrinsics: np.ndarray, camera_to_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Project world points (N, 3) into the image: ``λ u = K T_c⁻¹ P`` (the paper's eq. 2).

    Returns the pixel coordinates (N, 2) as (u, v) and the camera-frame depth z (N,);
    points behind the camera get z ≤ 0 and meaningless pixels.
    """
    world_to_camera = np.linalg.inv(np.asarray(camera_to_world, dtype=np.float64))
    pts = np.asarray(points_world, dtype=np.float64)
    cam = pts @ world_to_camera[:3, :3].T + world_to_camera[:3, 3]
    z = cam[:, 2]
    safe = np.where(np.abs(z) < 1e-9, 1e-9, z)
    uvw = cam @ np.asarray(intrinsics, dtype=np.float64).T
    return uvw[:, :2] / safe[:, None], z


def egocentric_to_world(pose: Pose2D, forward: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) of points given ``forward`` / ``left`` metres in the agent's floor frame."""
    theta = math.radians(pose.heading_deg)
    c, s = math.cos(theta), math.sin(theta)
    x = pose.x + forward * c - left * s
    y = pose.y + forward * s + left * c
    return x, y


def camera_pose(
    x: float, y: float, heading_deg: float, height: float, pitch_down_deg: float = 0.0
) -> np.ndarray:
    """4×4 OpenCV-convention ``camera_to_world`` of a camera at (x, y, height) looking along
    ``heading_deg`` and pitched down by ``pitch_down_deg``."""
    th, p = math.radians(heading_deg), math.radians(pitch_down_deg)
    forward = np.array([math.cos(p) * math.cos(th), math.cos(p) * math.sin(th), -math.sin(p)])
    right = np.array([math.sin(th), -math.cos(th), 0.0])
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, down, forward, (x, y, height)
    return pose


def intrinsics_from_fov(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """Pinhole K with square pixels and the principal point at the image centre."""
    f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
