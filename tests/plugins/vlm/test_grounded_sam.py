"""grounded_sam on tiny random GroundingDINO and SAM checkpoints loaded from disk."""

from __future__ import annotations

import numpy as np
import pytest

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_plugins.vlm.grounded_sam import category_phrase, nms

SPEC = load_plugins().stages.get("segmenter", "grounded_sam")
CATEGORIES = ["Apple", "Fridge", "CounterTop", "DiningTable", "Mug", "Wall", "Floor"]


def _segmenter(tiny_models, **params):
    values = {"detector": str(tiny_models.grounding_dino), "sam": str(tiny_models.sam),
              "categories": CATEGORIES, **params}
    return SPEC.build(SPEC.params.model_validate(values), BuildContext(seed=0))


def test_category_phrases():
    assert category_phrase("CounterTop") == "counter top"
    assert category_phrase("TVStand") == "tv stand"
    assert category_phrase("Apple") == "apple"


def test_nms_drops_overlapping_boxes():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 10, 10], [20, 20, 30, 30]], dtype=float)
    assert nms(boxes, np.array([0.9, 0.8, 0.7]), 0.5) == [0, 2]


def test_prompts_cover_the_vocabulary_within_the_text_budget(tiny_models):
    segmenter = _segmenter(tiny_models, max_prompt_tokens=8)
    phrases = [p for group in segmenter.prompts for p in group]
    assert phrases[:2] == [("ground", "Floor", True), ("carpet", "Carpet", True)]
    assert {c for _, c, t in phrases if not t} == set(CATEGORIES) - {"Floor"}
    assert len(segmenter.prompts) > 1
    assert segmenter.categories[-1] == "Carpet"  # traversable categories join the vocabulary


def test_segmentation_is_well_formed(tiny_models, make_observation):
    segmenter = _segmenter(tiny_models, box_threshold=0.0, text_threshold=0.0, max_detections=5)
    observation = make_observation(120, 160)
    segmentation = segmenter.segment(observation)
    assert segmentation.class_ids.shape == (120, 160) and segmentation.class_ids.dtype == np.int32
    assert segmentation.traversable.shape == (120, 160) and segmentation.traversable.dtype == bool
    assert segmentation.instance_ids.dtype == np.int32 and segmentation.scores.dtype == np.float32
    assert segmentation.categories == segmenter.categories
    assert segmentation.class_ids.min() >= -1 and segmentation.class_ids.max() < len(segmentation.categories)
    assert (segmentation.class_ids >= 0).any(), "with zero thresholds every query is kept"
    assert 0 < len(np.unique(segmentation.instance_ids[segmentation.instance_ids > 0])) <= 5
    assert not (segmentation.traversable & (segmentation.instance_ids > 0)).any()
    assert ((segmentation.scores >= 0) & (segmentation.scores <= 1)).all()
    detections = segmenter.detect(__import__("PIL").Image.fromarray(observation.rgb))
    masks = segmenter.masks(__import__("PIL").Image.fromarray(observation.rgb), detections)
    assert masks.shape == (len(detections), 120, 160) and masks.dtype == bool


def test_high_thresholds_give_an_empty_segmentation(tiny_models, make_observation):
    segmentation = _segmenter(tiny_models, box_threshold=1.0).segment(make_observation(60, 80))
    assert (segmentation.class_ids == -1).all() and not segmentation.traversable.any()


def test_vocabulary_defaults_to_the_environment(tiny_models):
    from step_framework.vocabulary import Vocabulary

    class Env:
        def vocabulary(self):
            return Vocabulary(("Apple", "Floor", "Carpet", "Wall", "Mat"), structural={"Floor", "Carpet", "Wall", "Mat"},
                              traversable={"Floor", "Carpet", "Mat"})

    params = SPEC.params(detector=str(tiny_models.grounding_dino), sam=str(tiny_models.sam))
    segmenter = SPEC.build(params, BuildContext(seed=0, stages={"environment": Env()}))
    assert segmenter.categories == ("Apple", "Floor", "Carpet", "Wall", "Mat")
    assert "Mat" in segmenter.traversable_categories  # the environment's walkable categories
    assert ("mat", "Mat", False) not in [p for group in segmenter.prompts for p in group]
    with pytest.raises(UserError, match="needs a category vocabulary"):
        SPEC.build(params, BuildContext(seed=0))


def test_unloadable_checkpoint_is_a_clear_error(tmp_path, tiny_models):
    with pytest.raises(UserError, match="cannot load grounded_sam checkpoints"):
        _segmenter(tiny_models, detector=str(tmp_path / "missing"), local_files_only=True)


@pytest.mark.parametrize("dtype", ["bfloat16"])  # float16 works too, but CPU kernels are slow
def test_half_precision_runs(tiny_models, make_observation, dtype):
    import torch

    segmenter = _segmenter(tiny_models, dtype=dtype, box_threshold=0.0, text_threshold=0.0, max_detections=3)
    assert next(segmenter.sam.parameters()).dtype == getattr(torch, dtype)
    segmentation = segmenter.segment(make_observation(60, 80))
    assert segmentation.class_ids.shape == (60, 80) and segmentation.scores.dtype == np.float32
