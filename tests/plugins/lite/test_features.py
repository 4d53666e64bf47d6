"""STEP-lite's input encoding: where labels and markers land, and what the history says."""

from __future__ import annotations

import dataclasses

import numpy as np

from step_framework.types import Decision, Subgoal
from step_plugins.lite.features import (
    HISTORY,
    HISTORY_TOKENS,
    MAP_SIDE,
    MAX_MARKERS,
    Categories,
    encode,
    history_tokens,
)
from step_plugins.vlm.pointing import PromptPoints

POINTS = PromptPoints(
    view_size=(320, 240), map_size=(630, 480),
    view_markers={3: (160.0, 200.0), 1: (40.0, 230.0)},
    map_markers={3: (240.0, 120.0), 1: (120.0, 240.0)},
    map_labels=(("Bowl", 240.0, 60.0), ("Fridge", 420.0, 240.0), ("Bowl", 30.0, 450.0)),
    map_agent=(239.5, 239.5),
)
CATEGORIES = Categories(["Fridge", "Bowl"])


def _encode(subgoal: Subgoal, history: list[Decision] = ()) -> object:
    view = np.zeros((240, 320, 3), dtype=np.uint8)
    world = np.zeros((480, 630, 3), dtype=np.uint8)
    world[:, 480:] = 255  # the legend panel is cut off
    return encode(view, world, POINTS, CATEGORIES, subgoal, None, list(history))


def test_the_target_heat_peaks_at_its_labels_and_the_legend_is_cut_off():
    x = _encode(Subgoal("navigate", "Bowl"))
    scale = MAP_SIDE / 480
    target = x.heat[0]
    assert target[round(60 * scale), round(240 * scale)] > 0.99
    assert target[round(450 * scale), round(30 * scale)] > 0.99
    assert target[round(240 * scale), round(420 * scale)] < 1e-3  # the Fridge is not the target
    assert x.heat[1].max() == 0.0  # no receptacle
    assert x.map_rgb.max() == 0  # the white legend is not in the square


def test_a_put_subgoal_aims_at_its_receptacle():
    x = _encode(Subgoal("put", "Bowl", "Fridge"))
    scale = MAP_SIDE / 480
    assert x.heat[0][round(240 * scale), round(420 * scale)] > 0.99
    assert x.tokens[1] == CATEGORIES.index("Fridge")


def test_markers_are_rows_in_id_order_with_offsets_to_the_nearest_target_label():
    x = _encode(Subgoal("navigate", "Bowl"))
    assert list(x.marker_ids[:3]) == [1, 3, -1] and x.markers.shape == (MAX_MARKERS, 12)
    marker3 = x.markers[1]
    assert np.allclose(marker3[:2], [2 * 160 / 320 - 1, 2 * 200 / 240 - 1])
    assert np.allclose(marker3[2:4], [0.0, -0.5], atol=1e-6)  # (240, 120) of a 480 square
    dx, dy, dist, found = marker3[4:8]
    assert found == 1.0 and np.isclose(dx, 0.0, atol=1e-6) and np.isclose(dy, -0.25)  # Bowl at (240, 60)
    assert np.isclose(dist, 0.25) and x.markers[1, 8:].tolist() == [0.0, 0.0, 0.0, 0.0]
    assert x.geometry[3] == 1.0 and np.isclose(x.geometry[1], -0.75, atol=0.01)


def test_an_unknown_category_maps_to_index_zero_and_no_map_means_zero_map_inputs():
    x = encode(None, None, PromptPoints(), CATEGORIES, Subgoal("pickup", "Kettle"), "Apple", [])
    assert x.tokens.tolist()[1] == 0 and x.tokens[3] == 1
    assert x.view.max() == 0 and x.map_rgb.max() == 0 and x.heat.max() == 0 and (x.marker_ids == -1).all()


MARKER_4 = Decision(kind="marker", marker_id=4)
PICKUP = Decision(kind="interaction", action="PickupObject", target="Apple")


def test_history_keeps_the_last_decisions_left_padded():
    tokens = history_tokens([MARKER_4, Decision(kind="base_action", action="RotateRight"), PICKUP,
                             Decision(kind="stop"), Decision(kind="navigate", target="Fridge")])
    assert tokens[:HISTORY - 5].tolist() == [0] * (HISTORY - 5)
    assert [HISTORY_TOKENS[t] for t in tokens[-5:]] == ["marker", "RotateRight", "interaction", "stop", "other"]
    assert len(history_tokens([Decision(kind="base_action", action="MoveAhead")] * 20)) == HISTORY


class _Worded(Decision):
    """A decision that describes itself in other words: the features must not read them."""

    def describe(self) -> str:
        raise AssertionError("STEP-lite's features read describe()")


def test_history_features_come_from_the_record_fields_never_from_describe():
    history = [MARKER_4, PICKUP, Decision(kind="base_action", action="LookDown"), Decision(kind="stop")]
    worded = [_Worded(**{f.name: getattr(d, f.name) for f in dataclasses.fields(d)}) for d in history]
    plain, reworded = _encode(Subgoal("pickup", "Bowl"), history), _encode(Subgoal("pickup", "Bowl"), worded)
    assert np.array_equal(plain.history, reworded.history) and plain.history[-4:].tolist() == [1, 7, 6, 8]


def test_sight_features_follow_the_models_two_categories_and_the_reach():
    from step_plugins.data.sight import REACH_M, ObjectSight, Sight

    def seen(range_m: float | None) -> ObjectSight:
        return ObjectSight(pixels=50, range_m=range_m, distance_m=range_m, bearing_deg=45.0, u=0.75, v=0.5)

    sight = Sight({"Bowl": seen(REACH_M - 0.2), "Fridge": seen(REACH_M + 0.5)}, clear_ahead_m=1.0)
    take = _encode(Subgoal("pickup", "Bowl"))
    assert take.sight.sum() == 0  # not measured
    take = encode(np.zeros((240, 320, 3), np.uint8), None, POINTS, CATEGORIES, Subgoal("pickup", "Bowl"), None, [],
                  sight=sight).sight
    assert take[0] == 1 and list(take[1:3]) == [1, 1] and take[5] == 0.5 and take[6] == 0.5  # seen, in reach; 45° left, u
    assert take[8:15].sum() == 0 and take[15] == 0.2  # no receptacle; the floor ahead
    put = encode(np.zeros((240, 320, 3), np.uint8), None, POINTS, CATEGORIES, Subgoal("put", "Bowl", "Fridge"), None, [],
                 sight=sight).sight
    assert list(put[1:3]) == [1, 0] and put[8:15].sum() == 0  # a put aims at its receptacle, out of reach here
    unmeasured_depth = Sight({"Bowl": seen(None)}).objects
    assert list(encode(np.zeros((240, 320, 3), np.uint8), None, POINTS, CATEGORIES, Subgoal("pickup", "Bowl"), None,
                       [], sight=Sight(unmeasured_depth)).sight[1:4]) == [1, 0, 1]  # no depth: seen, far
