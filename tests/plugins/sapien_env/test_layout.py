"""The procedural apartments: determinism, connectivity, plausibility, breadth."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from step_plugins.sapien_env import layout, topdown
from step_plugins.sapien_env.vocabulary import OBJECT_RECEPTACLES, OBJECTS, RECEPTACLES


def _summary(lay: layout.Layout) -> list:
    return [(i.iid, i.category, i.x, i.y, i.z, i.yaw, i.parent, i.slot, [p.color for p in i.model.parts])
            for i in lay.instances.values()] + [r.rect for r in lay.rooms] + lay.doors


def test_same_seed_same_layout_and_objects_follow_their_own_seed():
    assert _summary(layout.generate(11, 4)) == _summary(layout.generate(11, 4))
    a, b = layout.generate(11, 4, object_seed=1), layout.generate(11, 4, object_seed=2)
    furniture = lambda lay: [(i.category, i.x, i.y) for i in lay.instances.values() if i.slot is None]  # noqa: E731
    assert furniture(a) == furniture(b)
    objects = lambda lay: [(i.category, i.x, i.y) for i in lay.instances.values() if i.slot is not None]  # noqa: E731
    assert objects(a) != objects(b)


def _flood_labels(free: np.ndarray) -> np.ndarray:
    """Reference: 4-connected flood fill from each unlabelled free cell in row-major order."""
    labels = np.zeros(free.shape, dtype=np.int32)
    for start in zip(*np.nonzero(free)):
        if labels[start]:
            continue
        labels[start] = labels.max() + 1
        stack = [start]
        while stack:
            r, c = stack.pop()
            for n in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= n[0] < free.shape[0] and 0 <= n[1] < free.shape[1] and free[n] and not labels[n]:
                    labels[n] = labels[start]
                    stack.append(n)
    return labels


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12))))
def test_components_are_the_4_connected_regions(free):
    got, want = layout.components(free), _flood_labels(free)
    assert got.shape == free.shape and ((got == 0) == ~free).all()
    assert got.max() == want.max()
    # the same regions under some renaming of the labels
    pairs = set(zip(got[free].tolist(), want[free].tolist()))
    assert len(pairs) == want.max()


@pytest.mark.parametrize("n_rooms", [1, 2, 3, 4])
def test_apartments_are_connected_and_every_piece_is_reachable(n_rooms):
    for seed in range(6):
        lay = layout.generate(seed, n_rooms)
        assert len(lay.rooms) == n_rooms and len(lay.doors) == n_rooms - 1
        free = lay.free_lattice()
        assert layout.components(free).max() == 1
        rows, cols = free.shape
        gx, gy = np.meshgrid(np.arange(cols) * layout.GRID, np.arange(rows) * layout.GRID)
        for inst in lay.instances.values():
            if inst.footprint is not None:
                assert (free & (layout.rect_distance(gx, gy, inst.footprint) <= 0.45)).any(), inst.category
        rects = [i.footprint for i in lay.instances.values() if i.footprint]
        for k, a in enumerate(rects):
            assert not any(layout.overlaps(a, b) for b in rects[k + 1:])


def test_objects_sit_on_plausible_receptacles():
    lay = layout.generate(3, 4)
    for inst in lay.instances.values():
        if inst.slot is not None:
            assert lay.instances[inst.parent].category in OBJECT_RECEPTACLES[inst.category]


def test_breadth_of_categories_rooms_and_carpets():
    objects, receptacles, kinds, carpeted = set(), set(), set(), 0
    for seed in range(30):
        lay = layout.generate(seed, 4)
        cats = {i.category for i in lay.instances.values()}
        objects |= cats & set(OBJECTS)
        receptacles |= cats & set(RECEPTACLES)
        kinds |= {r.kind for r in lay.rooms}
        carpeted += "Carpet" in cats
    assert len(objects) >= 30 and len(receptacles) >= 15
    assert kinds == {"Kitchen", "LivingRoom", "Bedroom", "Bathroom"}
    assert carpeted >= 5


def test_ground_truth_occupancy_agrees_with_the_lattice():
    lay = layout.generate(2, 3)
    res, origin = 0.05, (-0.5, -0.5)
    shape = (int((lay.bounds[3] + 1) / res), int((lay.bounds[2] + 1) / res))
    occ = topdown.occupancy(lay, res, origin, shape)
    free = lay.free_lattice()
    for r, c in zip(*np.nonzero(free)):
        row, col = int((r * layout.GRID - origin[1]) / res), int((c * layout.GRID - origin[0]) / res)
        assert not occ[row, col]
    for inst in lay.instances.values():
        if inst.footprint is not None:
            x0, y0, x1, y1 = inst.footprint
            assert occ[int(((y0 + y1) / 2 - origin[1]) / res), int(((x0 + x1) / 2 - origin[0]) / res)]
    image = topdown.render(lay, 20, agent=(1.0, 1.0, 90.0))
    assert image.dtype == np.uint8 and image.ndim == 3
