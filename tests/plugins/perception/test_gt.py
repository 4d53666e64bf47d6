import numpy as np
import pydantic
import pytest

from step_framework.errors import UserError
from step_framework.stages import BuildContext, Segmenter
from step_framework.types import Observation, Pose2D
from step_framework.vocabulary import Vocabulary
from step_plugins.perception import synthetic
from step_plugins.perception.gt import GtSegmenter, build
from step_plugins.perception.params import GtParams

WALKABLE = ("Floor", "Carpet")  # the traversable categories of these test worlds


def _obs(ids: np.ndarray, names: dict[int, str]) -> Observation:
    h, w = ids.shape
    return Observation(
        rgb=np.zeros((h, w, 3), np.uint8), depth=np.ones((h, w), np.float32), intrinsics=np.eye(3),
        camera_to_world=np.eye(4), pose=Pose2D(0, 0, 0), instance_ids=ids, instance_categories=names,
    )


def test_labels_and_traversable_follow_instance_categories(kitchen, categories):
    CATEGORIES = categories
    obs = synthetic.render(kitchen, Pose2D(-1.8, -0.2, 0.0))
    seg = GtSegmenter(CATEGORIES, WALKABLE).segment(obs)
    assert isinstance(GtSegmenter(CATEGORIES, WALKABLE), Segmenter)
    names = obs.instance_categories
    for instance_id in np.unique(obs.instance_ids):
        pixels = obs.instance_ids == instance_id
        expected = CATEGORIES.index(names[instance_id]) if instance_id else -1
        assert (seg.class_ids[pixels] == expected).all()
        assert (seg.traversable[pixels] == (names.get(instance_id) in ("Floor", "Carpet"))).all()
    assert seg.mask_of("DiningTable").any() and seg.mask_of("Carpet").any()
    assert seg.categories == CATEGORIES
    assert seg.class_ids.dtype == np.int32 and seg.traversable.dtype == bool


def test_unknown_names_unlisted_and_out_of_table_ids_are_unlabelled():
    ids = np.array([[0, 1, 2], [3, 99, -4]], dtype=np.int32)
    seg = GtSegmenter(("Floor", "Apple"), WALKABLE).segment(_obs(ids, {1: "Floor", 2: "Apple", 3: "Spaceship"}))
    assert seg.class_ids.tolist() == [[-1, 0, 1], [-1, -1, -1]]
    assert seg.traversable.tolist() == [[False, True, False], [False, False, False]]


def test_tables_follow_changing_instance_categories():
    seg = GtSegmenter(("Floor", "Apple", "Mug"), WALKABLE)
    ids = np.array([[1, 2]], dtype=np.int32)
    assert seg.segment(_obs(ids, {1: "Floor", 2: "Apple"})).class_ids.tolist() == [[0, 1]]
    assert seg.segment(_obs(ids, {1: "Floor", 2: "Mug"})).class_ids.tolist() == [[0, 2]]


def test_missing_instance_ids_is_a_clear_error():
    obs = _obs(np.zeros((2, 2), np.int32), {})
    obs.instance_ids = None
    with pytest.raises(ValueError, match="instance_ids"):
        GtSegmenter(("Floor",), WALKABLE).segment(obs)


def test_categories_and_traversable_come_from_the_environment_or_params():
    class Env:
        def vocabulary(self):
            return Vocabulary(("Mat", "Wall", "Apple"), structural={"Mat", "Wall"}, traversable={"Mat"})

    built = build(GtParams(), BuildContext(seed=0, stages={"environment": Env()}))
    assert built.categories == ("Mat", "Wall", "Apple") and built.traversable_names == {"Mat"}
    assert build(GtParams(categories=("Floor",)), BuildContext(seed=0)).categories == ("Floor",)
    with pytest.raises(UserError, match="vocabulary"):
        build(GtParams(), BuildContext(seed=0))
    with pytest.raises(pydantic.ValidationError):
        GtParams(categoires=("Floor",))
