import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from step_plugins.perception.labels import overlaps, place_labels


def _assert_valid(boxes, bounds, keep_out):
    placed = [b for b in boxes if b is not None]
    for i, a in enumerate(placed):
        assert 0 <= a[0] and a[2] <= bounds[0] and 0 <= a[1] and a[3] <= bounds[1]
        assert not any(overlaps(a, k) for k in keep_out)
        for b in placed[i + 1:]:
            assert not overlaps(a, b), (a, b)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 40), spread=st.floats(2.0, 300.0))
def test_no_overlaps_inside_bounds_and_off_the_agent(seed, n, spread):
    rng = np.random.default_rng(seed)
    anchors = 240 + rng.normal(0, spread, size=(n, 2)).clip(-230, 230)
    sizes = np.stack([rng.uniform(20, 90, n), rng.uniform(10, 16, n)], axis=1)
    keep_out = [(228.0, 228.0, 252.0, 252.0)]
    boxes = place_labels(anchors, sizes, (480, 480), keep_out=keep_out)
    assert len(boxes) == n
    _assert_valid(boxes, (480, 480), keep_out)
    for box, size in zip(boxes, sizes):
        if box is not None:
            assert np.allclose([box[2] - box[0], box[3] - box[1]], size)
    # the first (highest-priority) label always finds a place in a sparsely filled image
    assert boxes[0] is not None


def test_uncrowded_labels_stay_next_to_their_anchors():
    anchors = np.array([[100.0, 100.0], [300.0, 300.0], [100.0, 400.0]])
    boxes = place_labels(anchors, np.full((3, 2), 20.0), (480, 480))
    for (u, v), box in zip(anchors, boxes):
        cu, cv = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
        assert abs(cu - u) < 1 and 0 < v - cv < 20  # centred just above the anchor


def test_stacked_anchors_are_spread_apart():
    anchors = np.full((12, 2), 240.0)
    boxes = place_labels(anchors, np.tile([60.0, 14.0], (12, 1)), (480, 480))
    assert all(b is not None for b in boxes)
    _assert_valid(boxes, (480, 480), ())


def test_labels_too_big_for_the_image_are_dropped():
    boxes = place_labels(np.array([[10.0, 10.0]]), np.array([[500.0, 10.0]]), (480, 480))
    assert boxes == [None]
    assert place_labels(np.zeros((0, 2)), np.zeros((0, 2)), (480, 480)) == []
