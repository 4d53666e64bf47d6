"""Perception on frames SAPIEN really renders (no analytic shortcut): conventions and the map."""

import numpy as np
import pytest

from step_framework.types import Pose2D
from step_plugins.perception import synthetic
from step_plugins.perception.gt import GtSegmenter
from step_plugins.perception.params import SomParams, VoxelParams
from step_plugins.perception.som import SomPrompter
from step_plugins.perception.voxel import VoxelMapper

WALKABLE = ("Floor", "Carpet")  # the traversable categories of these test worlds


def _scene() -> synthetic.Scene:
    # faces on the 5 cm lattice lie mid-cell; walls are thinner than a cell
    scene = synthetic.room(6.0, wall=0.02)
    scene.add((1.0, -0.5, 0.0), (1.65, 0.55, 0.9), "DiningTable")
    scene.add((-2.0, 1.0, 0.0), (-1.55, 1.45, 0.8), "Chair")
    scene.add((0.5, 2.0, 0.0), (1.25, 2.6, 1.8), "Fridge")
    return scene


@pytest.fixture(scope="module")
def room():
    from step_plugins.perception.sapien_room import SapienRoom

    room = SapienRoom(_scene())
    yield room
    room.close()


def test_sapien_frames_follow_the_framework_conventions(room):
    pose = Pose2D(0.1, 0.1, 30.0)
    real = room.render(pose)
    analytic = synthetic.render(_scene(), pose)
    assert np.allclose(real.intrinsics, analytic.intrinsics)
    assert np.allclose(real.camera_to_world, analytic.camera_to_world, atol=1e-5)
    both = (real.depth > 0) & (analytic.depth > 0)
    assert both.mean() > 0.99
    assert np.median(np.abs(real.depth[both] - analytic.depth[both])) < 1e-3
    categories = ("Floor", "Wall", "DiningTable", "Chair", "Fridge")
    seg = GtSegmenter(categories, WALKABLE).segment(real)
    assert seg.traversable.any() and seg.mask_of("DiningTable").any()
    markers = SomPrompter(SomParams()).prompt(real, seg).markers
    assert len(markers) > 10
    assert all(seg.traversable[int(round(m.pixel[1])), int(round(m.pixel[0]))] for m in markers.values())


def test_full_turn_in_a_sapien_room_matches_the_ground_truth(room):
    mapper = VoxelMapper(VoxelParams())
    for pose in synthetic.turn_poses(0.1, 0.1, steps=4):
        m = mapper.update(room.render(pose), None)
    truth = room.layout.occupancy(m.resolution, m.origin, m.obstacle.shape, band=(0.1, 1.6))
    mapped = m.obstacle > 0
    iou = (mapped & truth).sum() / (mapped | truth).sum()
    assert iou >= 0.8, iou
    print(f"IoU {iou:.3f}")
