"""STEP-lite's where-to-look target: a known instance position lands in the right cell (and an
instance outside the window at the edge, in its direction), and the quality figures count it."""

from __future__ import annotations

import numpy as np

from step_plugins.data.records import Sample
from step_plugins.lite.dataset import where_of
from step_plugins.lite.features import MAP_SIDE
from step_plugins.lite.where import (
    GRID,
    FrequencyPrior,
    cell_index,
    clip_to_window,
    quality,
    target_distribution,
    true_cells,
)

CENTRE = (MAP_SIDE / 2, MAP_SIDE / 2)


def _cell(x: float, y: float) -> int:
    return int(y // (MAP_SIDE / GRID)) * GRID + int(x // (MAP_SIDE / GRID))


def test_an_instance_lands_in_its_cell_and_the_target_peaks_there():
    point = np.array([[10.0, 50.0]])  # model-map pixels: left of the agent, behind it
    assert cell_index(point).tolist() == [12 * GRID + 2] == [_cell(10, 50)]
    target = target_distribution(point, CENTRE)
    assert np.isclose(target.sum(), 1.0) and int(target.argmax()) == _cell(10, 50)
    assert true_cells(point, CENTRE).nonzero()[0].tolist() == [_cell(10, 50)]


def test_an_instance_outside_the_window_counts_at_the_edge_in_its_direction():
    far_right = clip_to_window(np.array([[MAP_SIDE * 3.0, CENTRE[1]]]), CENTRE)[0]
    assert far_right[0] > MAP_SIDE - 1 and np.isclose(far_right[1], CENTRE[1])
    far_up_left = clip_to_window(np.array([[CENTRE[0] - 100.0, CENTRE[1] - 200.0]]), CENTRE)[0]
    assert np.isclose(far_up_left[1], 0.0) and np.isclose(far_up_left[0], CENTRE[0] - 100.0 * 32 / 200)  # the same ray
    assert true_cells(np.array([[200.0, CENTRE[1]]]), CENTRE).nonzero()[0].tolist() == [_cell(63, 32)]


def test_two_instances_weigh_the_same():
    target = target_distribution(np.array([[2.0, 2.0], [60.0, 60.0]]), CENTRE)
    assert np.isclose(target[_cell(2, 2)], target[_cell(60, 60)]) and np.isclose(target.sum(), 1.0)


def test_a_sample_where_target_uses_the_categories_the_model_is_told_about():
    """A put aims at its receptacle: channel 0 is the Sink's instances, channel 1 is empty."""
    points = {"view_size": [320, 240], "map_size": [630, 480], "view_markers": {}, "map_markers": {}, "map_labels": [],
              "map_agent": [239.5, 239.5]}
    meta = {"points": points, "subgoal_spec": {"action": "put", "target": "Mug", "receptacle": "Sink"},
            "where": {"Mug": [[240.0, 60.0]], "Sink": [[75.0, 450.0], [2000.0, 239.5]]}}
    sample = Sample("s", "A", "action", "e", "l", "t", 0, 0, [], [], meta=meta)
    target, have, cells = where_of(sample)
    s = MAP_SIDE / 480
    assert have.tolist() == [True, False] and target[1].sum() == 0
    assert sorted(cells[0].nonzero()[0].tolist()) == sorted([_cell(75 * s, 450 * s), _cell(63.9, 239.5 * s)])
    meta["subgoal_spec"] = {"action": "pickup", "target": "Mug", "receptacle": None}
    target, have, cells = where_of(sample)
    assert have.tolist() == [True, False] and cells[0].nonzero()[0].tolist() == [_cell(240 * s, 60 * s)]
    assert where_of(Sample("s", "A", "action", "e", "l", "t", 0, 0, [], [], meta={**meta, "where": {}}))[1].tolist() == [False, False]


def test_quality_counts_mass_and_top_k_on_the_true_cells():
    cells = np.zeros((2, GRID * GRID), dtype=bool)
    cells[0, 5] = cells[1, 7] = True
    probs = np.full((2, GRID * GRID), 0.5 / (GRID * GRID - 1))
    probs[0, 5], probs[1, 9] = 0.5, 0.5  # the first finds its cell, the second does not
    q = quality(probs, cells)
    assert q["n"] == 2 and q["top1"] == 0.5 and np.isclose(q["mass"], (0.5 + 0.5 / 255) / 2)
    assert quality(probs, np.zeros_like(cells))["n"] == 0
    flat = quality(np.full((1, GRID * GRID), 1.0 / (GRID * GRID)), cells[:1])
    assert np.isclose(flat["top1"], 1 / (GRID * GRID)) and np.isclose(flat["top10"], 10 / (GRID * GRID))  # ties: no luck


def test_the_frequency_prior_learns_where_a_category_usually_is_and_which_labels_it_sits_at():
    prior = FrequencyPrior(n_categories=3)
    cats, uv = np.array([2, -1]), np.array([[10.0, 10.0], [0.0, 0.0]])
    for x in (10.0, 50.0):  # category 1 is found once at a label of category 2, once elsewhere
        cells = true_cells(np.array([[x, x]]), CENTRE)
        prior.add(1, target_distribution(np.array([[x, x]]), CENTRE), cells, cats, uv)
    plain = prior.predict(1)
    assert np.isclose(plain.sum(), 1.0) and plain[_cell(10, 10)] > plain[_cell(30, 5)]
    moved = prior.predict(1, np.array([2]), np.array([[30.0, 5.0]]))  # the label now shows elsewhere
    assert moved[_cell(30, 5)] > plain[_cell(30, 5)]
