"""The sample record: image roles, keyframe and history read from its fields, step-cot/1 still read."""

from __future__ import annotations

import json

import pytest

from step_framework.types import Decision
from step_plugins.data.records import IMAGE_ROLES, Sample

HISTORY = [
    Decision(kind="marker", marker_id=7),
    Decision(kind="base_action", action="RotateLeft"),
    Decision(kind="interaction", action="PutObject", target="Fridge"),
    Decision(kind="navigate", target="Sink"),
    Decision(kind="stop"),
]


def _sample(**changes) -> Sample:
    data = {
        "id": "anything", "stream": "A", "type": "action", "episode_id": "train-0003", "scene_id": "s",
        "task_type": "pick_and_place_simple", "step": 12, "subgoal_index": 1,
        "images": ["images/a.png", "images/b.png"], "messages": [], "label": None,
        "meta": {"history": [d.to_dict() for d in HISTORY]}, "image_roles": ["map", "view"],
    }
    return Sample.from_dict(json.loads(json.dumps({**data, **changes})))


def test_the_record_says_which_image_is_which():
    sample = _sample()
    assert sample.roles() == ["map", "view"] and set(sample.roles()) <= set(IMAGE_ROLES)
    assert (sample.image("view"), sample.image("map"), sample.image("north_map")) == ("images/b.png", "images/a.png", None)
    with pytest.raises(ValueError, match="1 image roles for 2 images"):
        _sample(image_roles=["view"]).roles()


def test_the_keyframe_comes_from_fields_not_from_the_id():
    assert _sample(id="x/y/z").keyframe() == ("train-0003", 12, 1)


def test_the_history_is_decision_records():
    assert _sample().history() == HISTORY
    assert _sample(meta={}).history() == []


def test_a_step_cot_1_sample_is_read_by_its_file_names_and_described_history():
    old = _sample(images=["images/e/t0012-g01-view.png", "images/e/t0012-g01-map.png", "images/e/t0012-g01-north.png"],
                  meta={"history": [d.describe() for d in HISTORY]}, image_roles=None)
    assert old.roles() == ["view", "map", "north_map"]
    assert old.history() == HISTORY
    with pytest.raises(ValueError, match="no image_roles"):
        _sample(image_roles=None).roles()
