import numpy as np
import pydantic
import pytest

from step_framework.stages import BuildContext, Mapper
from step_framework.types import EpisodeSpec, Pose2D
from step_framework.vocabulary import Vocabulary
from step_plugins.perception import synthetic
from step_plugins.perception.gt import GtSegmenter
from step_plugins.perception.params import VoxelParams
from step_plugins.perception.voxel import VoxelMapper, build

WALKABLE = ("Floor", "Carpet")  # the traversable categories of these test worlds
STRUCTURAL = ("Floor", "Carpet", "Wall")

EPISODE = EpisodeSpec("e", "objectnav", "find the apple")


def _wall_scene(distance: float) -> synthetic.Scene:
    scene = synthetic.Scene()
    scene.add((distance, -3.0, 0.0), (distance + 0.1, 3.0, 2.5), "Wall")
    return scene


def test_flat_wall_two_metres_ahead_is_a_line_forty_cells_ahead():
    mapper = VoxelMapper(VoxelParams())
    mapper.reset(EPISODE)
    pose = Pose2D(0.0, 0.0, 0.0)  # the centre of the map's middle cell
    obs = synthetic.render(_wall_scene(2.0), pose, pitch_down_deg=30.0)  # floor seen from 0.64 m on
    m = mapper.update(obs, None)
    row, col = m.world_to_cell(pose.x, pose.y)
    rows, cols = np.nonzero(m.obstacle)
    assert set(cols.tolist()) == {col + 40}
    # 90° hfov: the wall is seen 2 m to each side, a contiguous line of about 80 cells
    assert rows.min() <= row - 38 and rows.max() >= row + 38
    assert len(rows) == rows.max() - rows.min() + 1
    # the floor in front is explored but free
    assert m.explored[row, col + 14:col + 40].all()
    assert not m.obstacle[:, : col + 40].any()


def test_wall_heading_north_and_subsampled():
    mapper = VoxelMapper(VoxelParams(pixel_stride=4))
    pose = Pose2D(0.0, 0.0, 90.0)
    scene = synthetic.Scene()
    scene.add((-3.0, 1.5, 0.0), (3.0, 1.6, 2.5), "Wall")
    m = mapper.update(synthetic.render(scene, pose, pitch_down_deg=0.0), None)
    row, col = m.world_to_cell(pose.x, pose.y)
    rows, cols = np.nonzero(m.obstacle)
    assert set(rows.tolist()) == {row + 30}
    assert cols.min() <= col - 25 and cols.max() >= col + 25


def test_height_band_categories_and_channels(kitchen, categories):
    mapper = VoxelMapper(VoxelParams(), categories, STRUCTURAL, WALKABLE)
    seg = GtSegmenter(categories, WALKABLE)
    obs = synthetic.render(kitchen, Pose2D(-1.8, -0.2, 0.0))
    m = mapper.update(obs, seg.segment(obs))
    assert isinstance(mapper, Mapper)
    assert m.categories == ("DiningTable", "CounterTop", "Apple", "Bread", "Fridge", "Mug", "Chair")
    assert m.grid.shape == (2 + len(m.categories), 480, 480) and m.grid.dtype == np.uint8
    table = m.category_channel("DiningTable")
    apple = m.category_channel("Apple")
    assert table.any() and apple.any()
    # the apple sits on the table: its cells lie inside the table's footprint (± 1 cell)
    r, c = np.nonzero(apple)
    tr, tc = np.nonzero(table)
    assert tr.min() - 1 <= r.min() and r.max() <= tr.max() + 1 and tc.min() - 1 <= c.min() and c.max() <= tc.max() + 1
    # objects are obstacles; the carpet (5 mm high) and the floor are not
    assert m.obstacle[table > 0].mean() > 0.9
    carpet_r0, carpet_c0 = m.world_to_cell(-0.9, -0.9)
    carpet_r1, carpet_c1 = m.world_to_cell(0.4, 0.4)
    assert not m.obstacle[carpet_r0:carpet_r1, carpet_c0:carpet_c1].any()
    assert m.explored[carpet_r0:carpet_r1, carpet_c0:carpet_c1].mean() > 0.5


def _kitchen_mapper(kitchen, categories):
    """A mapper of the kitchen's categories after its first frame (at the origin, facing +x):
    (mapper, segmenter, that frame, the map)."""
    mapper = VoxelMapper(VoxelParams(), categories, STRUCTURAL, WALKABLE)
    seg = GtSegmenter(categories, WALKABLE)
    mapper.reset(EPISODE)
    first = synthetic.render(kitchen, Pose2D(0.0, 0.0, 0.0))
    return mapper, seg, first, mapper.update(first, seg.segment(first))


def test_persistent_in_place_and_local_updates(kitchen, categories):
    mapper, seg, first, m = _kitchen_mapper(kitchen, categories)
    origin = m.origin
    snapshot = m.grid.copy()
    second = synthetic.render(kitchen, Pose2D(0.25, 0.0, 180.0))
    m2 = mapper.update(second, seg.segment(second))
    assert m2 is m and m.origin == origin
    assert (m.grid >= snapshot).all()  # nothing is forgotten
    changed_rows, changed_cols = np.nonzero((m.grid != snapshot).any(axis=0))
    # cells in front of the agent looking along −x change; nothing behind it (x > 0.5 m)
    assert changed_cols.size and m.cell_to_world(0, changed_cols.max())[0] < 0.5
    assert m.agent_pose == Pose2D(0.25, 0.0, 180.0)
    assert m.trajectory == [(0.0, 0.0), (0.25, 0.0)]
    assert m.visited[m.world_to_cell(0.25, 0.0)] and m.visited.sum() == 2
    mapper.reset(EPISODE)
    fresh = mapper.update(first, seg.segment(first))
    assert fresh is not m and np.array_equal(fresh.grid, snapshot)


def test_start_position_is_the_middle_cell_centre():
    for x, y in ((0.0, 0.0), (1.25, -3.5), (0.013, 0.49)):
        mapper = VoxelMapper(VoxelParams())
        m = mapper.update(synthetic.render(_wall_scene(2.0), Pose2D(x, y, 0.0)), None)
        assert m.world_to_cell(x, y) == (240, 240)
        cx, cy = m.cell_to_world(240, 240)
        assert (cx, cy) == pytest.approx((round(x / 0.05) * 0.05, round(y / 0.05) * 0.05))


def test_origin_modes():
    scene = _wall_scene(2.0)
    start = VoxelMapper(VoxelParams(shape=(100, 200), resolution_m=0.1))
    m = start.update(synthetic.render(scene, Pose2D(3.0, -1.0, 0.0), pitch_down_deg=0.0), None)
    assert m.grid.shape[1:] == (100, 200)
    assert m.world_to_cell(3.0, -1.0) == (50, 100)
    fixed = VoxelMapper(VoxelParams(origin="fixed", fixed_origin=(-1.0, -2.0)))
    m = fixed.update(synthetic.render(scene, Pose2D(0.0, 0.0, 0.0), pitch_down_deg=0.0), None)
    assert m.origin == (-1.0, -2.0)


def test_min_points_filters_sparse_cells():
    obs = synthetic.render(_wall_scene(4.0), Pose2D(0.0, 0.0, 0.0), pitch_down_deg=0.0)
    dense = VoxelMapper(VoxelParams()).update(obs, None).obstacle.sum()
    sparse = VoxelMapper(VoxelParams(min_points=1000)).update(obs, None).obstacle.sum()
    assert dense > 0 and sparse == 0


def test_full_turn_matches_the_ground_truth_occupancy():
    # faces on the 5 cm lattice lie mid-cell; walls are thinner than a cell
    scene = synthetic.room(6.0, wall=0.02)
    scene.add((1.0, -0.5, 0.0), (1.65, 0.55, 0.9), "DiningTable")
    scene.add((-2.0, 1.0, 0.0), (-1.55, 1.45, 0.8), "Chair")
    mapper = VoxelMapper(VoxelParams())
    for pose in synthetic.turn_poses(0.1, 0.1, steps=4):
        m = mapper.update(synthetic.render(scene, pose), None)
    truth = scene.occupancy(m.resolution, m.origin, m.obstacle.shape, band=(0.1, 1.6))
    mapped = m.obstacle > 0
    iou = (mapped & truth).sum() / (mapped | truth).sum()
    assert iou >= 0.8, iou
    print(f"IoU {iou:.3f}")


def test_params_are_validated_and_build_uses_the_environment():
    with pytest.raises(pydantic.ValidationError):
        VoxelParams(shape=(2, 2))
    with pytest.raises(pydantic.ValidationError):
        VoxelParams(resolution_m=0)

    class Env:
        def vocabulary(self):
            return Vocabulary(("Floor", "Wall", "Carpet", "Door", "Apple", "Sofa"),
                              structural={"Floor", "Wall", "Carpet", "Door"}, traversable={"Floor", "Carpet"})

    mapper = build(VoxelParams(), BuildContext(seed=0, stages={"environment": Env()}))
    obs = synthetic.render(_wall_scene(2.0), Pose2D(0.0, 0.0, 0.0))
    assert mapper.update(obs, None).categories == ("Apple", "Sofa")


def test_segmented_obstacles_catch_low_solid_things():
    scene = synthetic.room(10.0)
    scene.add((1.0, -0.5, 0.0), (1.5, 0.5, 0.06), "Bathtub")  # lower than the 0.1 m band
    categories = ("Floor", "Wall", "Bathtub")
    obs = synthetic.render(scene, Pose2D(0.0, 0.0, 0.0))
    seg = GtSegmenter(categories, WALKABLE).segment(obs)
    m = VoxelMapper(VoxelParams(), categories, STRUCTURAL, WALKABLE).update(obs, seg)
    r0, c0 = m.world_to_cell(1.05, -0.45)
    r1, c1 = m.world_to_cell(1.45, 0.45)
    assert m.obstacle[r0:r1 + 1, c0:c1 + 1].mean() > 0.9
    height_only = VoxelMapper(VoxelParams(segmented_obstacles=False), categories, STRUCTURAL, WALKABLE).update(obs, seg)
    assert not height_only.obstacle[r0:r1 + 1, c0:c1 + 1].any()
    no_segmenter = VoxelMapper(VoxelParams()).update(obs, None)
    assert not no_segmenter.obstacle[r0:r1 + 1, c0:c1 + 1].any()


def test_gap_filling_makes_far_tops_solid_but_never_bridges_floor():
    scene = synthetic.room(14.0)
    scene.add((4.0, -1.0, 0.0), (5.0, -0.2, 0.9), "CounterTop")
    scene.add((4.0, 0.2, 0.0), (5.0, 1.0, 0.9), "CounterTop")  # a floor gap of 0.4 m between
    categories = ("Floor", "Wall", "CounterTop")
    obs = synthetic.render(scene, Pose2D(0.0, 0.0, 0.0), pitch_down_deg=15.0)
    seg = GtSegmenter(categories, WALKABLE).segment(obs)
    maps = {gap: VoxelMapper(VoxelParams(fill_gaps_m=gap, max_depth_m=8.0), categories, STRUCTURAL, WALKABLE).update(obs, seg)
            for gap in (0.0, 0.5)}
    m = maps[0.5]
    r0, c0 = m.world_to_cell(4.05, -0.95)
    r1, c1 = m.world_to_cell(4.95, -0.25)
    sparse = maps[0.0].obstacle[r0:r1 + 1, c0:c1 + 1].mean()
    solid = m.obstacle[r0:r1 + 1, c0:c1 + 1].mean()
    assert sparse < 0.5 and solid > 0.9, (sparse, solid)
    # the floor strip between the two counters stays free (its points are 0.9 m lower)
    g0, gc0 = m.world_to_cell(4.1, -0.15)
    g1, gc1 = m.world_to_cell(4.9, 0.15)
    assert not m.obstacle[g0:g1 + 1, gc0:gc1 + 1].any()


def test_the_held_object_is_not_mapped_as_an_obstacle():
    scene = synthetic.Scene()
    mug = scene.add((0.3, -0.1, 1.0), (0.45, 0.1, 1.3), "Mug")  # carried in front of the camera
    pose = Pose2D(0.0, 0.0, 0.0)
    seen = synthetic.render(scene, pose, pitch_down_deg=30.0)
    assert (seen.instance_ids == mug).any()
    free = VoxelMapper(VoxelParams()).update(seen, None)
    assert free.obstacle.any()  # not held: an obstacle like any other
    seen.held_object, seen.held_object_id = "Mug", mug
    oracle = GtSegmenter(("Floor", "Mug"), WALKABLE).segment(seen)  # gt says which pixels are held
    assert oracle.held is not None and oracle.held.any()
    assert not VoxelMapper(VoxelParams(), traversable=WALKABLE).update(seen, oracle).obstacle.any()
    # without a segmenter the mapper cannot tell: it never reads the simulator's instance ids
    assert VoxelMapper(VoxelParams()).update(seen, None).obstacle.any()
    seen.held_object_id = None  # a learned segmenter: the held category within reach is dropped
    segmentation = GtSegmenter(("Floor", "Mug"), WALKABLE).segment(seen)
    assert segmentation.held is None
    assert not VoxelMapper(VoxelParams(), traversable=WALKABLE).update(seen, segmentation).obstacle.any()


def test_the_revision_goes_up_exactly_when_the_grid_changes(kitchen, categories):
    mapper, seg, first, m = _kitchen_mapper(kitchen, categories)
    assert m.revision == 1  # a new map (revision 0) that the first frame wrote
    grid = m.grid.copy()
    mapper.update(first, seg.segment(first))  # the same frame again: every cell it sets is set
    assert m.revision == 1 and np.array_equal(m.grid, grid)
    turned = synthetic.render(kitchen, Pose2D(0.0, 0.0, 180.0))
    mapper.update(turned, seg.segment(turned))
    assert m.revision == 2 and not np.array_equal(m.grid, grid)
    # only a category cell is new: the revision still goes up
    apple = m.categories.index("Apple")
    cells = np.argwhere(m.grid[2 + apple])
    m.grid[2 + apple][tuple(cells[0])] = 0
    mapper.update(turned, seg.segment(turned))
    mapper.update(first, seg.segment(first))
    assert m.grid[2 + apple][tuple(cells[0])] == 1 and m.revision == 3
