import numpy as np
import pydantic
import pytest

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, Pose2D
from step_plugins.perception import synthetic
from step_plugins.perception.gt import GtSegmenter
from step_plugins.perception.noisy import NoisySegmenter, hashed_uniform
from step_plugins.perception.params import NoisyParams

WALKABLE = ("Floor", "Carpet")  # the traversable categories of these test worlds
STRUCTURAL = ("Floor", "Carpet", "Wall")

POSE = Pose2D(-1.8, -0.2, 10.0)
OBJECTS = ("DiningTable", "CounterTop", "Apple", "Bread", "Fridge", "Mug", "Chair")


@pytest.fixture
def obs(kitchen):
    return synthetic.render(kitchen, POSE)


NO_NOISE = dict(miss_instance_rate=0.0, confusion_rate=0.0, boundary_px=0, missed_floor_rate=0.0,
                floor_patch_rate=0.0)


def _noisy(categories, seed=0, **kw) -> NoisySegmenter:
    noisy = NoisySegmenter(GtSegmenter(categories, WALKABLE), NoisyParams(**{**NO_NOISE, **kw}), seed, STRUCTURAL)
    noisy.reset(EpisodeSpec("e", "t", "", seed=3))
    return noisy


def _object_pixels(seg):
    return np.isin(seg.class_ids, [seg.categories.index(c) for c in OBJECTS])


def test_zero_rates_change_nothing(obs, categories):
    clean = GtSegmenter(categories, WALKABLE).segment(obs)
    noisy = _noisy(categories).segment(obs)
    assert np.array_equal(clean.class_ids, noisy.class_ids)
    assert np.array_equal(clean.traversable, noisy.traversable)


def test_all_instances_missed(obs, categories):
    clean = GtSegmenter(categories, WALKABLE).segment(obs)
    noisy = _noisy(categories, miss_instance_rate=1.0).segment(obs)
    objects = _object_pixels(clean)
    assert objects.any()
    assert (noisy.class_ids[objects] == -1).all()
    # structure and floor are not objects
    assert np.array_equal(noisy.class_ids[~objects], clean.class_ids[~objects])
    assert np.array_equal(noisy.traversable, clean.traversable)


def test_miss_rate_is_about_the_fraction_of_instances():
    ids = np.arange(1, 2001, dtype=np.int64)
    assert abs((hashed_uniform(ids, 1, 2, 3) < 0.3).mean() - 0.3) < 0.04


def test_confusion_never_keeps_the_true_class(obs, categories):
    clean = GtSegmenter(categories, WALKABLE).segment(obs)
    noisy = _noisy(categories, confusion_rate=1.0).segment(obs)
    objects = _object_pixels(clean)
    assert (noisy.class_ids[objects] != clean.class_ids[objects]).all()
    assert _object_pixels(noisy)[objects].all()  # confused into another *object* category
    # an instance is relabelled as a whole
    for instance_id in np.unique(obs.instance_ids[objects]):
        assert np.unique(noisy.class_ids[obs.instance_ids == instance_id]).size == 1


def test_erosion_and_dilation(obs, categories):
    clean = GtSegmenter(categories, WALKABLE).segment(obs)
    eroded = _noisy(categories, boundary_px=-2).segment(obs)
    dilated = _noisy(categories, boundary_px=3).segment(obs)
    n_clean = _object_pixels(clean).sum()
    assert _object_pixels(eroded).sum() < n_clean
    assert (_object_pixels(eroded) <= _object_pixels(clean)).all()  # erosion only removes
    assert _object_pixels(dilated).sum() > n_clean
    assert (_object_pixels(clean) <= _object_pixels(dilated)).all()
    # dilated objects cover floor, which stops being traversable
    assert dilated.traversable.sum() < clean.traversable.sum()
    assert not (dilated.traversable & _object_pixels(dilated)).any()


def test_missed_floor(obs, categories):
    noisy = _noisy(categories, missed_floor_rate=1.0).segment(obs)
    assert not noisy.traversable.any()
    assert not noisy.mask_of("Floor").any()
    clean = GtSegmenter(categories, WALKABLE).segment(obs)
    patches = _noisy(categories, floor_patch_rate=0.5, patch_px=8).segment(obs)
    kept = patches.traversable.sum() / clean.traversable.sum()
    assert 0.3 < kept < 0.7
    assert (patches.traversable <= clean.traversable).all()


def test_seeded_reproducible_and_persistent(obs, categories):
    a = _noisy(categories, seed=5, miss_instance_rate=0.5, floor_patch_rate=0.3)
    b = _noisy(categories, seed=5, miss_instance_rate=0.5, floor_patch_rate=0.3)
    c = _noisy(categories, seed=6, miss_instance_rate=0.5, floor_patch_rate=0.3)
    sa, sb, sc = a.segment(obs), b.segment(obs), c.segment(obs)
    assert np.array_equal(sa.class_ids, sb.class_ids)
    assert not np.array_equal(sa.traversable, sc.traversable)
    # per-frame errors change from frame to frame; per-episode ones do not
    frames = [a.segment(obs).traversable for _ in range(3)]
    assert not all(np.array_equal(frames[0], f) for f in frames[1:])
    sticky = _noisy(categories, seed=5, floor_patch_rate=0.3, persistence="episode")
    first = sticky.segment(obs).traversable
    assert all(np.array_equal(first, sticky.segment(obs).traversable) for _ in range(3))


def test_defaults_are_noisy(obs, categories):
    clean = GtSegmenter(categories, WALKABLE).segment(obs)
    noisy = NoisySegmenter(GtSegmenter(categories, WALKABLE), NoisyParams(), 0, STRUCTURAL)
    noisy.reset(EpisodeSpec("e", "t", "", seed=3))
    frames = [noisy.segment(obs) for _ in range(5)]
    assert all((f.class_ids != clean.class_ids).any() for f in frames)


def test_builds_through_the_registry_and_validates_params():
    registry = load_plugins().stages
    spec = registry.get("segmenter", "noisy")
    params = spec.params.model_validate({"base": "gt", "base_params": {"categories": ["Floor", "Apple"]},
                                         "miss_instance_rate": 0.2})
    stage = spec.build(params, BuildContext(seed=4, registry=registry))
    assert isinstance(stage.base, GtSegmenter) and stage.seed == 4
    with pytest.raises(pydantic.ValidationError):
        NoisyParams(miss_instance_rate=1.5)
    with pytest.raises(pydantic.ValidationError):
        NoisyParams(boundary_px=99)
    with pytest.raises(Exception, match="unknown segmenter"):
        spec.build(spec.params.model_validate({"base": "nope"}), BuildContext(seed=0, registry=registry))
    with pytest.raises(UserError, match="registry"):
        spec.build(params, BuildContext(seed=4))
