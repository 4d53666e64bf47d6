"""What the view shows of the subgoal's objects, by depth (``meta.sight``)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from step_framework.types import EpisodeSpec, Observation, PlannerInput, Pose2D, Segmentation, Subgoal
from step_plugins.data.sight import MIN_PIXELS, Sight, sight_at

CATEGORIES = ("Floor", "Wall", "Fridge", "Apple")


def _input(subgoal: Subgoal | None, depth_m: float = 1.2, category: str = "Apple", size: int = 20,
           chair_m: float | None = None) -> PlannerInput:
    """A 120×160 view, camera along +x at 1.5 m: a ``size``² patch of ``category`` right of the
    middle at ``depth_m``, floor below; ``chair_m``: something not floor in the lower middle."""
    h, w = 120, 160
    k = np.array([[80.0, 0, 79.5], [0, 80.0, 59.5], [0, 0, 1]])
    c2w = np.eye(4)
    c2w[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    c2w[:3, 3] = (0, 0, 1.5)
    ids = np.zeros((h, w), np.int32)
    depth = np.full((h, w), 5.0, np.float32)
    ids[40:40 + size, 100:100 + size] = CATEGORIES.index(category)
    depth[40:40 + size, 100:100 + size] = depth_m
    if chair_m is not None:
        ids[80:100, 70:90] = CATEGORIES.index("Wall")
        depth[80:100, 70:90] = chair_m
    observation = Observation(np.zeros((h, w, 3), np.uint8), depth, k, c2w, Pose2D(0, 0, 0))
    return PlannerInput("", observation, EpisodeSpec("e", "t", ""), subgoal=subgoal,
                        segmentation=Segmentation(ids, CATEGORIES, ids == 0))


def test_the_subgoals_object_in_view_is_measured_by_depth():
    seen = sight_at(_input(Subgoal("pickup", "Apple"), depth_m=1.2))
    assert seen is not None and set(seen.objects) == {"Apple"}
    apple = seen.objects["Apple"]
    assert apple.pixels == 400
    assert apple.range_m == pytest.approx(1.2, abs=0.15)  # straight camera-to-surface distance
    assert apple.bearing_deg < 0  # right of the middle is to the right
    assert 100 / 160 <= apple.u <= 120 / 160 and 40 / 120 <= apple.v <= 60 / 120
    far = sight_at(_input(Subgoal("pickup", "Apple"), depth_m=3.0)).objects["Apple"]
    assert far.range_m > apple.range_m + 1.5


def test_only_the_subgoals_categories_count_and_a_few_pixels_are_not_a_sighting():
    assert sight_at(_input(Subgoal("pickup", "Apple"), category="Fridge")).objects == {}
    put = sight_at(_input(Subgoal("put", "Apple", "Fridge"), category="Fridge"))
    assert set(put.objects) == {"Fridge"}  # a put aims at its receptacle
    speck = int(np.sqrt(MIN_PIXELS - 1))
    assert sight_at(_input(Subgoal("pickup", "Apple"), size=speck)).objects == {}


def test_the_free_floor_ahead_stops_at_what_is_not_floor():
    open_floor = sight_at(_input(Subgoal("pickup", "Apple"))).clear_ahead_m
    blocked = sight_at(_input(Subgoal("pickup", "Apple"), chair_m=0.8)).clear_ahead_m
    assert blocked == pytest.approx(0.8, abs=0.05) and open_floor > 2.0


def test_it_survives_json_and_needs_a_segmentation():
    seen = sight_at(_input(Subgoal("pickup", "Apple")))
    assert Sight.from_dict(json.loads(json.dumps(seen.to_dict()))) == seen
    assert sight_at(dataclasses.replace(_input(Subgoal("pickup", "Apple")), segmentation=None)) is None
    assert sight_at(_input(None)).objects == {}
