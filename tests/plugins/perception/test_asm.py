import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from step_framework.stages import MapRenderer
from step_framework.types import Pose2D, SemanticMap
from step_plugins.perception import palette
from step_plugins.perception.asm import AsmRenderer, world_to_pixel_affine
from step_plugins.perception.labels import overlaps
from step_plugins.perception.params import AsmParams

CATS = ("CounterTop", "DiningTable", "Apple", "Mug", "Fridge")


def _map(categories=CATS, pose=Pose2D(0.0, 0.0, 0.0), size=200) -> SemanticMap:
    grid = np.zeros((len(categories) + 2, size, size), dtype=np.uint8)
    grid[SemanticMap.EXPLORED] = 1
    return SemanticMap(grid, tuple(categories), 0.05, (-size * 0.025, -size * 0.025), pose)


def _paint(m: SemanticMap, category: str | None, x0, y0, x1, y1, obstacle=True) -> None:
    r0, c0 = m.world_to_cell(x0, y0)
    r1, c1 = m.world_to_cell(x1, y1)
    if obstacle:
        m.grid[SemanticMap.OBSTACLE, r0:r1 + 1, c0:c1 + 1] = 1
    if category:
        m.category_channel(category)[r0:r1 + 1, c0:c1 + 1] = 1


def _colour(renderer: AsmRenderer, m: SemanticMap, category: str) -> tuple[int, ...]:
    return tuple(int(c) for c in renderer.colours(m.categories)[3 + m.categories.index(category)])


def _px(rendered, x, y) -> tuple[int, int]:
    u, v, _ = rendered.world_to_pixel @ [x, y, 1.0]
    return int(round(u)), int(round(v))


@pytest.mark.parametrize("normalize", [True, False])
@pytest.mark.parametrize("heading", [0.0, 90.0, 33.0, 250.0])
def test_world_to_pixel_is_where_things_are_drawn(normalize, heading):
    m = _map(pose=Pose2D(0.3, -0.2, heading))
    renderer = AsmRenderer(AsmParams(heading_normalization=normalize, legend=False, max_labels=0, dilation_m=0))
    for x, y in [(1.0, 1.0), (-2.0, 0.5), (0.4, -2.5)]:
        _paint(m, "Mug", x - 0.1, y - 0.1, x + 0.1, y + 0.1)
    rendered = renderer.render(m)
    assert isinstance(renderer, MapRenderer)
    mug = _colour(renderer, m, "Mug")
    for x, y in [(1.0, 1.0), (-2.0, 0.5), (0.4, -2.5)]:
        u, v = _px(rendered, x, y)
        assert tuple(rendered.image[v, u]) == mug
        # and 30 cm away there is no mug
        u2, v2 = _px(rendered, x + 0.3, y)
        assert tuple(rendered.image[v2, u2]) != mug
    assert np.allclose(rendered.pixel_to_world @ rendered.world_to_pixel, np.eye(3))
    assert rendered.heading_normalized is normalize
    # the agent sits at the image centre
    assert _px(rendered, 0.3, -0.2) == (239, 239) or _px(rendered, 0.3, -0.2) == (240, 240)


def test_heading_normalisation_turns_the_image():
    for heading in (0.0, 90.0, 180.0, 270.0, 45.0):
        h = math.radians(heading)
        m = _map(pose=Pose2D(0.0, 0.0, heading))
        ahead = (1.5 * math.cos(h), 1.5 * math.sin(h))
        _paint(m, None, ahead[0] - 0.1, ahead[1] - 0.1, ahead[0] + 0.1, ahead[1] + 0.1)
        up = AsmRenderer(AsmParams(legend=False, dilation_m=0)).render(m)
        north = AsmRenderer(AsmParams(legend=False, dilation_m=0, heading_normalization=False)).render(m)
        ys, xs = np.nonzero((up.image == palette.OBSTACLE).all(axis=2))
        # heading up: the obstacle in front is straight above the agent
        assert abs(xs.mean() - 239.5) < 2 and ys.mean() < 239.5 - 50
        ys, xs = np.nonzero((north.image == palette.OBSTACLE).all(axis=2))
        # north up: it lies in the heading's compass direction (image v grows southwards)
        assert np.allclose([xs.mean() - 239.5, 239.5 - ys.mean()], [60 * math.cos(h), 60 * math.sin(h)], atol=2)
    # a quarter turn of the agent is a quarter turn of the heading-up image
    a = world_to_pixel_affine((0, 0), 0.0, 12, 480, True)
    b = world_to_pixel_affine((0, 0), 90.0, 12, 480, True)
    m0, m1 = _map(pose=Pose2D(0, 0, 0.0)), _map(pose=Pose2D(0, 0, 90.0))
    for mm in (m0, m1):
        _paint(mm, "Fridge", 1.0, 0.5, 2.0, 0.8)
        _paint(mm, "Apple", -1.0, 1.0, -0.8, 1.6)
    r = AsmParams(legend=False, max_labels=0, trajectory=False, dilation_m=0)
    i0 = AsmRenderer(r).render(m0).image
    i1 = AsmRenderer(r).render(m1).image
    assert not np.array_equal(a, b)
    assert (np.rot90(i1, k=-1) == i0).all(axis=2).mean() > 0.99


def test_aggregate_prefers_focus_then_fine_over_coarse():
    m = _map()
    _paint(m, "CounterTop", 1.0, -1.0, 2.0, 1.0)
    _paint(m, "Apple", 1.4, -0.1, 1.6, 0.1)
    renderer = AsmRenderer(AsmParams(legend=False, max_labels=0))
    plain = renderer.render(m)
    u, v = _px(plain, 1.5, 0.0)
    assert tuple(plain.image[v, u]) == _colour(renderer, m, "Apple")  # fine over coarse
    u2, v2 = _px(plain, 1.2, -0.8)
    assert tuple(plain.image[v2, u2]) == _colour(renderer, m, "CounterTop")  # over the obstacle
    focused = renderer.render(m, focus=["CounterTop"])
    assert tuple(focused.image[v, u]) == _colour(renderer, m, "CounterTop")  # task-relevant wins
    both = renderer.render(m, focus=["Apple", "CounterTop"])
    assert tuple(both.image[v, u]) == _colour(renderer, m, "Apple")
    only = AsmRenderer(AsmParams(legend=False, max_labels=0, focus_only=True)).render(m, focus=["Apple"])
    assert tuple(only.image[v2, u2]) == palette.OBSTACLE  # Object Filtering hides the counter


def test_obstacles_are_dilated_by_delta():
    m = _map()
    r, c = m.world_to_cell(1.0, 1.0)
    m.grid[SemanticMap.OBSTACLE, r, c] = 1
    for delta, radius in ((0.0, 0), (0.1, 2), (0.25, 5)):
        rendered = AsmRenderer(AsmParams(legend=False, dilation_m=delta, heading_normalization=False,
                                         window_m=10.0, image_px=200)).render(m)  # 1 px per cell
        ys, xs = np.nonzero((rendered.image == palette.OBSTACLE).all(axis=2))
        assert xs.max() - xs.min() + 1 == 2 * radius + 1
        assert ys.max() - ys.min() + 1 == 2 * radius + 1


def _crowded(seed: int, n_categories: int = 40) -> tuple[SemanticMap, list[str]]:
    rng = np.random.default_rng(seed)
    cats = [f"Thing{i}" for i in range(n_categories)]
    m = _map(cats, pose=Pose2D(0.0, 0.0, float(rng.uniform(0, 360))), size=240)
    for i, name in enumerate(cats):
        for _ in range(int(rng.integers(1, 4))):
            x, y = rng.uniform(-3.0, 3.0, size=2)
            w, h = rng.uniform(0.1, 0.6, size=2)
            _paint(m, name, x, y, x + w, y + h)
    return m, cats


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), goal=st.integers(0, 39))
def test_crowded_map_labels_never_overlap_and_the_goal_is_always_labelled(seed, goal):
    m, cats = _crowded(seed)
    renderer = AsmRenderer(AsmParams(max_labels=40))
    rendered = renderer.render(m, focus=[cats[goal]])
    visible = {c for c in cats if (np.all(rendered.image[:, :480] == _colour(renderer, m, c), axis=2)).any()}
    names = [label.category for label in rendered.labels]
    if cats[goal] in visible:
        assert cats[goal] in names
        assert names[0] == cats[goal]  # the goal is placed first
    boxes = [label.box for label in rendered.labels]
    for i, a in enumerate(boxes):
        assert 0 <= a[0] and a[2] <= 480 and 0 <= a[1] and a[3] <= 480
        for b in boxes[i + 1:]:
            assert not overlaps(a, b)
    assert len(rendered.labels) >= 10
    centre = 239.5
    agent = (centre - 10, centre - 10, centre + 10, centre + 10)
    assert not any(overlaps(b, agent) for b in boxes)


def test_labels_anchor_on_their_regions_and_carry_world_points():
    m = _map(pose=Pose2D(0.0, 0.0, 30.0))
    _paint(m, "Fridge", 2.0, 2.0, 2.6, 2.3)
    _paint(m, "Apple", -1.5, 0.3, -1.4, 0.4)
    _paint(m, "Apple", 1.5, -2.0, 1.6, -1.9)
    renderer = AsmRenderer(AsmParams(legend=False, dilation_m=0))
    image_before_labels = AsmRenderer(AsmParams(legend=False, dilation_m=0, max_labels=0)).render(m).image
    rendered = renderer.render(m, focus=["Apple"])
    assert [label.category for label in rendered.labels] == ["Apple", "Apple", "Fridge"]
    for label in rendered.labels:
        u, v = (int(round(p)) for p in label.anchor_pixel)
        assert tuple(image_before_labels[v, u]) == _colour(renderer, m, label.category)
        x, y = label.world
        assert m.category_channel(label.category)[m.world_to_cell(x, y)]
        assert label.box[0] <= label.label_pixel[0] <= label.box[2]


def test_legend_trajectory_and_out_of_map_windows():
    m = _map()
    _paint(m, "Fridge", 1.0, 1.0, 1.5, 1.5)
    m.trajectory = [(-2.0, -2.0), (-1.0, -2.0), (0.0, 0.0)]
    params = AsmParams(legend_width_px=150)
    rendered = AsmRenderer(params).render(m, focus=["Fridge"])
    assert rendered.image.shape == (480, 630, 3)
    legend = rendered.image[:, 480:]
    assert (legend == palette.TRAJECTORY).all(axis=2).any() and (legend == palette.AGENT).all(axis=2).any()
    fridge = _colour(AsmRenderer(params), m, "Fridge")
    assert (legend == fridge).all(axis=2).any()
    u, v = _px(rendered, -1.5, -2.0)
    assert (np.abs(rendered.image[v - 1:v + 2, u - 1:u + 2].astype(int) - palette.TRAJECTORY).sum(axis=2) < 60).any()
    # the agent far outside the mapped area: an all-unexplored window, no crash
    m.agent_pose = Pose2D(100.0, 100.0, 0.0)
    far = AsmRenderer(params).render(m)
    assert (far.image[:50, :50] == palette.UNEXPLORED).all() and far.labels == []


def test_goal_label_is_drawn_for_tiny_and_off_window_regions():
    m = _map(pose=Pose2D(0.0, 0.0, 0.0), size=400)  # a 20 m map, a 12 m window
    r, c = m.world_to_cell(1.0, 1.0)
    m.category_channel("Apple")[r, c] = 1  # one cell: below min_region_cells
    _paint(m, "Fridge", 8.0, -0.2, 8.5, 0.2)  # 8 m east: outside the window
    renderer = AsmRenderer(AsmParams(min_region_cells=4))
    assert renderer.render(m).labels == []
    for focus in (["Apple"], ["Fridge"], ["Apple", "Fridge"]):
        rendered = renderer.render(m, focus=focus)
        assert [label.category for label in rendered.labels] == focus
    fridge = renderer.render(m, focus=["Fridge"]).labels[0]
    # heading east, heading-up: the fridge lies straight up, so its anchor sits on the top border
    assert abs(fridge.anchor_pixel[0] - 239.5) < 2 and fridge.anchor_pixel[1] <= 5
    assert fridge.world == pytest.approx((8.025, 0.0), abs=0.05)
    legend = renderer.render(m, focus=["Fridge"]).image[:, 480:]
    assert (legend == _colour(renderer, m, "Fridge")).all(axis=2).any()


def test_a_renderer_that_saw_other_maps_draws_what_a_fresh_one_draws():
    """Colour tables are kept per category list and legend panels per entries: another list, or
    the same names with another focus, must not reuse them."""
    first = _map(categories=("Fridge", "Mug"))
    _paint(first, "Mug", 0.5, 0.5, 1.0, 1.0)
    second = _map(categories=CATS)
    _paint(second, "Apple", 0.5, 0.5, 1.0, 1.0)
    _paint(second, "Fridge", -1.5, -1.0, -0.5, 0.0)
    used = AsmRenderer(AsmParams())
    used.render(first, focus=["Mug"])
    again, fresh = used.render(second, focus=["Apple"]), AsmRenderer(AsmParams()).render(second, focus=["Apple"])
    assert np.array_equal(again.image, fresh.image)
    assert again.labels == fresh.labels
    u, v = _px(fresh, 0.75, 0.75)
    assert tuple(fresh.image[v, u]) == _colour(AsmRenderer(AsmParams()), second, "Apple")
    refocused = used.render(second, focus=["Fridge"])
    assert np.array_equal(refocused.image, AsmRenderer(AsmParams()).render(second, focus=["Fridge"]).image)
    assert not np.array_equal(refocused.image[:, 480:], again.image[:, 480:])  # the legend marks the focus


def _same(a, b) -> bool:
    return np.array_equal(a.image, b.image) and a.labels == b.labels and np.array_equal(a.world_to_pixel, b.world_to_pixel)


def test_a_map_of_the_same_revision_and_pose_is_rendered_again_as_before():
    """With a revision the last render is given again, as a copy, while nothing it reads changed;
    a new revision, pose, focus or trajectory renders afresh; without one every call renders."""
    m = _map()
    m.revision = 0
    _paint(m, "Apple", 0.5, 0.5, 1.0, 1.0)
    renderer = AsmRenderer(AsmParams())
    first = renderer.render(m, focus=["Apple"])
    again = renderer.render(m, focus=["Apple"])
    assert _same(again, first) and again.image is not first.image
    again.image[:] = 0  # a caller drawing on its copy spoils no later render
    assert _same(renderer.render(m, focus=["Apple"]), first)

    _paint(m, "Mug", -1.0, 0.5, -0.5, 1.0)
    assert _same(renderer.render(m, focus=["Apple"]), first)  # the same revision: the mapper said "unchanged"
    m.revision = 1
    grown = renderer.render(m, focus=["Apple"])
    assert _same(grown, AsmRenderer(AsmParams()).render(m, focus=["Apple"])) and not _same(grown, first)
    for changed in (dict(agent_pose=Pose2D(0.2, 0.0, 0.0)), dict(trajectory=[(0.0, 0.0), (0.5, 0.0)])):
        other = SemanticMap(**{**vars(m), **changed})
        other.grid = m.grid
        assert _same(renderer.render(other, focus=["Apple"]), AsmRenderer(AsmParams()).render(other, focus=["Apple"]))
    assert _same(renderer.render(m, focus=["Mug"]), AsmRenderer(AsmParams()).render(m, focus=["Mug"]))

    unversioned = _map()
    plain = AsmRenderer(AsmParams())
    before = plain.render(unversioned, focus=["Apple"])
    _paint(unversioned, "Apple", 0.5, 0.5, 1.0, 1.0)
    assert not _same(plain.render(unversioned, focus=["Apple"]), before)
