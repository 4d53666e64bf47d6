import math

import numpy as np
import pytest

from step_framework.types import Pose2D
from step_plugins.perception.geometry import (
    camera_pose,
    egocentric_to_world,
    intrinsics_from_fov,
    pixel_rays,
    project_points,
)


def test_camera_pose_is_a_rigid_opencv_frame():
    pose = camera_pose(1.0, 2.0, 30.0, 1.5, pitch_down_deg=20.0)
    r = pose[:3, :3]
    assert np.allclose(r.T @ r, np.eye(3))
    assert np.isclose(np.linalg.det(r), 1.0)
    # optical axis (camera z) points along the heading and down
    th, p = math.radians(30), math.radians(20)
    assert np.allclose(r[:, 2], [math.cos(p) * math.cos(th), math.cos(p) * math.sin(th), -math.sin(p)])
    # image y (down) has a negative world z component
    assert r[2, 1] < 0


def test_projection_and_backprojection_round_trip():
    k = intrinsics_from_fov(320, 240, 90.0)
    pose = camera_pose(0.3, -0.2, 75.0, 1.5, 30.0)
    rng = np.random.default_rng(0)
    pixels = rng.uniform([0, 0], [319, 239], size=(50, 2))
    depth = rng.uniform(0.5, 5.0, size=50)
    rays = np.c_[pixels, np.ones(50)] @ np.linalg.inv(k).T
    world = (rays * depth[:, None]) @ pose[:3, :3].T + pose[:3, 3]
    back, z = project_points(world, k, pose)
    assert np.allclose(back, pixels, atol=1e-6)
    assert np.allclose(z, depth)


def test_pixel_rays_match_the_inverse_intrinsics():
    k = intrinsics_from_fov(8, 6, 60.0)
    rays = pixel_rays(k, 6, 8, stride=2)
    assert rays.shape == (12, 3)
    assert np.allclose(rays[:, 2], 1.0)
    assert np.allclose(rays[1], np.linalg.inv(k) @ [2, 0, 1], atol=1e-6)


@pytest.mark.parametrize("heading", [0.0, 90.0, 217.0])
def test_egocentric_frame(heading):
    pose = Pose2D(1.0, -1.0, heading)
    x, y = egocentric_to_world(pose, np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    h = math.radians(heading)
    assert np.allclose([x[0], y[0]], [1 + math.cos(h), -1 + math.sin(h)])
    # left is 90° counter-clockwise from forward
    assert np.allclose([x[1], y[1]], [1 - math.sin(h), -1 + math.cos(h)])
