import math

import numpy as np
import pytest

from step_framework.stages import MarkerPrompter
from step_framework.types import Pose2D, Segmentation
from step_plugins.perception import synthetic
from step_plugins.perception.geometry import project_points
from step_plugins.perception.gt import GtSegmenter
from step_plugins.perception.params import SomParams
from step_plugins.perception.som import SomPrompter

WALKABLE = ("Floor", "Carpet")  # the traversable categories of these test worlds


def _cluttered() -> synthetic.Scene:
    scene = synthetic.room(8.0)
    rng = np.random.default_rng(1)
    for _ in range(14):
        x, y = rng.uniform(0.6, 3.5), rng.uniform(-2.5, 2.5)
        w, d, h = rng.uniform(0.15, 0.5, size=3)
        scene.add((x, y, 0.0), (x + w, y + d, h), "Chair")
    return scene


def test_known_world_point_lands_on_its_pixel():
    # level camera 1.5 m up, 90° hfov at 320x240: f = 160, principal point (159.5, 119.5)
    scene = synthetic.room(10.0)
    obs = synthetic.render(scene, Pose2D(0.0, 0.0, 0.0), pitch_down_deg=0.0)
    prompter = SomPrompter(SomParams(step_m=0.5, max_forward_m=4.0, max_lateral_m=1.0, min_spacing_px=0))
    world, pixels, z = prompter.candidates(obs)
    for (x, y, _), (u, v), depth in zip(world, pixels, z):
        # forward = x, left = y; image u grows to the right (−y), v grows down
        assert u == pytest.approx(159.5 - 160.0 * y / x, abs=0.5)
        assert v == pytest.approx(119.5 + 160.0 * 1.5 / x, abs=0.5)
        assert depth == pytest.approx(x)
    # a pitched, rotated camera: the projected pixel's ray hits the floor at the world point
    obs = synthetic.render(scene, Pose2D(0.4, -0.3, 63.0), pitch_down_deg=25.0)
    markers = SomPrompter(SomParams()).prompt(obs, None).markers
    assert markers
    for marker in markers.values():
        u, v = marker.pixel
        ray = np.linalg.inv(obs.intrinsics) @ [u, v, 1.0]
        direction = obs.camera_to_world[:3, :3] @ ray
        origin = obs.camera_to_world[:3, 3]
        hit = origin + direction * (-origin[2] / direction[2])
        assert np.allclose(hit[:2], marker.world[:2], atol=1e-6)
        assert marker.world[2] == 0.0
        # and the rendered depth at that pixel agrees (the point is on visible floor)
        assert obs.depth[int(round(v)), int(round(u))] == pytest.approx(ray[2] * (-origin[2] / direction[2]), rel=0.03)


@pytest.mark.parametrize("heading", [0.0, 35.0, 90.0, 200.0, 300.0])
def test_markers_never_fall_on_obstacles(heading):
    scene = _cluttered()
    obs = synthetic.render(scene, Pose2D(0.0, 0.0, heading))
    seg = GtSegmenter(("Floor", "Wall", "Chair"), WALKABLE).segment(obs)
    markers = SomPrompter(SomParams()).prompt(obs, seg).markers
    for m in markers.values():
        u, v = int(round(m.pixel[0])), int(round(m.pixel[1]))
        du, dv = np.meshgrid(np.arange(-2, 3), np.arange(-2, 3))
        disc = du**2 + dv**2 <= 4  # clearance_px = 2
        assert seg.traversable[v - 2:v + 3, u - 2:u + 3][disc].all()
        for box in scene.boxes:
            inside = box.lo[0] <= m.world[0] <= box.hi[0] and box.lo[1] <= m.world[1] <= box.hi[1]
            assert not inside, f"marker {m.marker_id} at {m.world} is inside {box.category}"


def test_ids_order_spacing_and_grid():
    obs = synthetic.render(synthetic.room(10.0), Pose2D(0.0, 0.0, 0.0), pitch_down_deg=35.0)
    params = SomParams(step_m=0.25, max_forward_m=3.0, max_lateral_m=2.0)
    result = SomPrompter(params).prompt(obs, None)
    ids = sorted(result.markers)
    assert ids == list(range(1, len(ids) + 1))
    keys = [(result.markers[i].grid_index[0], -result.markers[i].grid_index[1]) for i in ids]
    assert keys == sorted(keys)  # nearest row first, then left to right
    for i in ids:
        n, m = result.markers[i].grid_index
        x, y, _ = result.markers[i].world
        assert 1 <= n <= 12 and abs(m) <= 8
        assert (x, y) == pytest.approx((n * 0.25, m * 0.25))
    pixels = np.array([result.markers[i].pixel for i in ids])
    d = np.linalg.norm(pixels[:, None] - pixels[None], axis=2) + np.eye(len(ids)) * 1e9
    assert d.min() >= 2.4 * 8 - 1e-9
    # within a row, left-to-right in the image too
    rows: dict[int, list[float]] = {}
    for i in ids:
        rows.setdefault(result.markers[i].grid_index[0], []).append(result.markers[i].pixel[0])
    assert all(us == sorted(us) for us in rows.values())


def test_occluded_points_are_dropped_by_the_depth_check():
    scene = synthetic.room(10.0)
    scene.add((2.0, -3.0, 0.0), (2.1, 3.0, 1.4), "Wall")  # a wall 2 m ahead, below the camera
    obs = synthetic.render(scene, Pose2D(0.0, 0.0, 0.0), pitch_down_deg=20.0)
    everything = Segmentation(np.zeros(obs.depth.shape, np.int32), ("Floor",), np.ones(obs.depth.shape, bool))
    prompter = SomPrompter(SomParams(min_spacing_px=0, clearance_px=0, overhead_check=False))
    markers = prompter.prompt(obs, everything).markers
    world, pixels, z = prompter.candidates(obs)
    inside = (pixels[:, 0] >= 0) & (pixels[:, 0] < 320) & (pixels[:, 1] >= 0) & (pixels[:, 1] < 240) & (z > 0)
    assert (world[inside, 0] > 2.1).any()  # far grid points do project into the image ...
    assert markers and all(m.world[0] <= 2.0 + 1e-9 for m in markers.values())  # ... but are hidden
    # the column check also drops the points at the foot of the wall (no room to stand there)
    checked = SomPrompter(SomParams(min_spacing_px=0, clearance_px=0)).prompt(obs, everything).markers
    assert checked and all(m.world[0] < 2.0 - 0.1 for m in checked.values())


def test_floor_seen_under_a_table_gets_no_marker():
    scene = synthetic.room(10.0)
    top = scene.add((1.0, -1.0, 0.72), (1.8, 1.0, 0.76), "DiningTable")  # a top on thin legs
    for x, y in ((1.0, -1.0), (1.75, -1.0), (1.0, 0.95), (1.75, 0.95)):
        scene.add((x, y, 0.0), (x + 0.05, y + 0.05, 0.72), "DiningTable")
    obs = synthetic.render(scene, Pose2D(0.0, 0.0, 0.0), pitch_down_deg=30.0)
    seg = GtSegmenter(("Floor", "Wall", "DiningTable"), WALKABLE).segment(obs)
    under = [i for i, name in obs.instance_categories.items() if name == "Floor"]
    assert top and np.isin(obs.instance_ids, under).any()
    loose = SomPrompter(SomParams(overhead_check=False, min_spacing_px=0)).prompt(obs, seg).markers
    strict = SomPrompter(SomParams(min_spacing_px=0)).prompt(obs, seg).markers

    def below_top(m):
        return 1.0 <= m.world[0] <= 1.8 and -1.0 <= m.world[1] <= 1.0

    assert any(below_top(m) for m in loose.values())  # the floor under the top is visible ...
    assert strict and not any(below_top(m) for m in strict.values())  # ... but not a place to go


def test_drawing_scales_with_resolution_and_leaves_the_input_alone():
    scene = synthetic.room(10.0)
    for width, height in ((320, 240), (640, 480)):
        obs = synthetic.render(scene, Pose2D(0.0, 0.0, 0.0), width=width, height=height)
        before = obs.rgb.copy()
        result = SomPrompter(SomParams()).prompt(obs, None)
        assert np.array_equal(obs.rgb, before)
        assert result.image.shape == obs.rgb.shape and result.image.dtype == np.uint8
        radius = max(7, round(width / 40))
        for m in result.markers.values():
            u, v = int(round(m.pixel[0])), int(round(m.pixel[1]))
            if not (radius + 2 <= u < width - radius - 2 and radius <= v < height - radius):
                continue  # a mark cut by the image border
            ring = result.image[v, u + radius - 1:u + radius + 2].max(axis=1)
            assert ring.min() < 100, "dark rim at the marker radius"
            assert (result.image[v - radius // 2, u - radius // 2] > 200).all(), "white disc"
        assert len(result.markers) > 10
    assert isinstance(SomPrompter(SomParams()), MarkerPrompter)


def test_empty_view_gives_no_markers():
    obs = synthetic.render(synthetic.room(10.0), Pose2D(0.0, 0.0, 0.0), pitch_down_deg=-60.0)  # looking up
    result = SomPrompter(SomParams()).prompt(obs, None)
    assert result.markers == {}
    assert np.array_equal(result.image, obs.rgb)


def test_marker_ranges():
    obs = synthetic.render(synthetic.room(20.0), Pose2D(0.0, 0.0, 0.0), pitch_down_deg=20.0)
    markers = SomPrompter(SomParams(step_m=0.5, max_forward_m=2.0, max_lateral_m=0.5, min_spacing_px=0)).prompt(
        obs, None).markers
    assert {m.grid_index for m in markers.values()} <= {(n, k) for n in range(1, 5) for k in (-1, 0, 1)}
    assert all(math.hypot(*m.world[:2]) <= math.hypot(2.0, 0.5) + 1e-9 for m in markers.values())
