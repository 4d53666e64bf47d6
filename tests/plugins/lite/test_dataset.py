"""STEP-lite's arrays from a dataset folder: read from the sample records' fields, in both formats."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from step_plugins.lite.dataset import LiteArrays, build
from step_plugins.lite.features import CHOICES

from .conftest import as_step_cot_1, rewritten

CATEGORIES = ["Bowl", "Sink"]


def _assert_same(a: LiteArrays, b: LiteArrays) -> None:
    assert a.inputs.keys() == b.inputs.keys()
    for name in a.inputs:
        assert np.array_equal(a.inputs[name], b.inputs[name]), name
    for name in ("kind", "marker", "known", "sector", "episode", "direction_row", "direction_heat", "direction_sector"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.dropped == b.dropped


def test_a_step_cot_1_dataset_gives_the_same_arrays(lite_dataset, tmp_path):
    old = rewritten(lite_dataset, tmp_path / "v1", as_step_cot_1)
    sample = json.loads((old / "data" / "train-00000-of-00001.jsonl").read_text().splitlines()[2])
    assert "image_roles" not in sample and sample["meta"]["history"] == ["RotateRight"]
    now = build(lite_dataset, "train", CATEGORIES)
    assert len(now.direction_row) > 0 and now.inputs["history"].max() > 0
    _assert_same(build(old, "train", CATEGORIES), now)


def _opaque_and_map_first(sample: dict) -> dict:
    """The same sample under a meaningless id, its images listed map first."""
    out = dict(sample, id="sample-" + hashlib.sha256(sample["id"].encode()).hexdigest()[:12])
    if len(sample["images"]) == 2:
        out["images"], out["image_roles"] = sample["images"][::-1], sample["image_roles"][::-1]
    return out


def test_ids_are_never_parsed_and_images_are_found_by_their_role(lite_dataset, tmp_path):
    moved = rewritten(lite_dataset, tmp_path / "opaque", _opaque_and_map_first)
    _assert_same(build(moved, "train", CATEGORIES), build(lite_dataset, "train", CATEGORIES))


def test_base_labels_of_on_policy_samples_are_the_experts_named_action_not_the_next_pose(lite_dataset, tmp_path):
    """Where the learner acted, the next keyframe's pose is its move: an on-policy sample's
    ``meta.expert_action`` is the base label instead, and an explorer's marker (no expert action)
    is dropped."""
    def named(action):
        def change(sample: dict) -> dict:
            if sample["stream"] == "A" and (sample.get("label") or {}).get("kind") == "marker":
                sample["meta"]["expert_action"] = action
            return sample
        return change

    everything = build(lite_dataset, "train", CATEGORIES, "all")
    was_marker = everything.kind == CHOICES.index("marker")
    markers = int(was_marker.sum())
    left = build(rewritten(lite_dataset, tmp_path / "left", named("RotateLeft")), "train", CATEGORIES, "base")
    assert markers > 0 and len(left) == len(everything)
    assert (left.kind[was_marker] == CHOICES.index("RotateLeft")).all()
    assert np.array_equal(left.kind[~was_marker], everything.kind[~was_marker])

    def explorer_at_even_steps(sample: dict) -> dict:
        if sample["stream"] == "A" and (sample.get("label") or {}).get("kind") == "marker":
            even = sample["step"] % 2 == 0
            sample["meta"]["expert_action"] = None if even else "MoveAhead"
        return sample

    mixed = build(rewritten(lite_dataset, tmp_path / "mixed", explorer_at_even_steps), "train", CATEGORIES, "base")
    dropped = mixed.dropped.get("no_expert_base_action", 0)
    assert 0 < dropped < markers and len(mixed) == len(everything) - dropped
    assert (mixed.kind == CHOICES.index("MoveAhead")).sum() >= markers - dropped


def test_the_plan_position_of_a_sample_made_before_it_was_stored_comes_from_the_breakdown(lite_dataset, tmp_path):
    """``meta.subgoals_left`` is what the planner computes live; a dataset made before it gets
    the same value from each episode's breakdown sample (its own list of subgoals)."""
    stored = build(lite_dataset, "train", CATEGORIES, "all")
    assert set(np.unique(stored.inputs["plan"])) > {1}  # last subgoals and earlier ones

    def forget(sample: dict) -> dict:
        sample.get("meta", {}).pop("subgoals_left", None)
        return sample

    def no_breakdown(sample: dict) -> dict:
        forget(sample)
        if sample["type"] == "breakdown":
            sample["type"], sample["meta"] = "breakdown_gone", {}
        return sample

    assert np.array_equal(build(rewritten(lite_dataset, tmp_path / "old", forget), "train", CATEGORIES).inputs["plan"],
                          stored.inputs["plan"])
    unknown = build(rewritten(lite_dataset, tmp_path / "bare", no_breakdown), "train", CATEGORIES).inputs["plan"]
    assert (unknown == 0).all()


def _rows(arrays: LiteArrays, keep: np.ndarray) -> dict[str, np.ndarray]:
    """Every per-row array of ``arrays`` at the rows ``keep``."""
    out = {f"input_{k}": v[keep] for k, v in arrays.inputs.items()}
    out.update({k: getattr(arrays, k)[keep] for k in ("kind", "marker", "known", "sector", "episode", "where",
                                                       "where_have", "where_cells")})
    return out


def _label_drops(arrays: LiteArrays) -> dict[str, int]:
    """The dropped Stream A labels (not the direction questions about their keyframes)."""
    return {k: v for k, v in arrays.dropped.items() if not k.startswith("direction_")}


def test_the_search_teachers_openings_and_closings_are_choices_with_their_category(containers_dataset):
    from step_plugins.lite.dataset import categories_of
    from step_plugins.lite.features import Categories

    assert categories_of(containers_dataset) == ["Bowl"]  # the subgoals' categories, as before
    categories = categories_of(containers_dataset, containers=True)
    assert categories == ["Bowl", "Fridge"]  # and the containers the labels open
    arrays = build(containers_dataset, "train", categories, containers=True)
    fridge = Categories(categories).index("Fridge")
    opened, closed = arrays.kind == CHOICES.index("open"), arrays.kind == CHOICES.index("close")
    assert opened.sum() == closed.sum() == 8  # one of each per train episode
    assert (arrays.container[opened | closed] == fridge).all() and (arrays.container[~(opened | closed)] == -1).all()
    assert (arrays.marker[opened | closed] == -1).all()
    assert (arrays.kind == CHOICES.index("interact")).sum() == 8  # the subgoal's own PickupObject Bowl
    assert _label_drops(arrays) == {"foreign_interaction": 8}  # the Cup: no choice picks up another object


def test_without_containers_their_labels_are_dropped_and_the_other_rows_are_the_same(containers_dataset):
    categories = ["Bowl", "Fridge"]
    old = build(containers_dataset, "train", categories)
    new = build(containers_dataset, "train", categories, containers=True)
    assert _label_drops(old) == {"foreign_interaction": 24}  # open, close and the Cup of each of 8 episodes
    assert len(old) == len(new) - 16 and (old.container == -1).all()
    assert not np.isin(old.kind, [CHOICES.index("open"), CHOICES.index("close")]).any()
    kept = ~np.isin(new.kind, [CHOICES.index("open"), CHOICES.index("close")])
    mine, theirs = _rows(old, np.ones(len(old), dtype=bool)), _rows(new, kept)
    for name in mine:
        assert np.array_equal(mine[name], theirs[name]), name


def test_a_container_outside_the_vocabulary_is_dropped_and_counted(containers_dataset):
    arrays = build(containers_dataset, "train", CATEGORIES, containers=True)
    assert _label_drops(arrays) == {"foreign_interaction": 8, "container_not_in_vocabulary": 16}


def test_the_container_column_changes_no_fingerprint_of_arrays_without_container_labels(containers_dataset, lite_dataset):
    from step_plugins.lite.provenance import arrays_sha256

    plain = build(lite_dataset, "train", CATEGORIES)
    switched = build(lite_dataset, "train", CATEGORIES, containers=True)  # the switch alone: no label to map
    assert arrays_sha256(plain) == arrays_sha256(switched)
    with_labels = build(containers_dataset, "train", ["Bowl", "Fridge"], containers=True)
    moved = LiteArrays(**{**vars(with_labels), "container": np.where(with_labels.container >= 0, 0, -1)})
    assert arrays_sha256(moved) != arrays_sha256(with_labels)


def test_the_search_teachers_walks_are_navigate_choices_with_their_category_only_with_the_part(navigate_dataset):
    from step_plugins.lite.dataset import categories_of
    from step_plugins.lite.features import NAVIGATE, Categories

    assert categories_of(navigate_dataset, containers=True) == ["Bowl", "Fridge"]
    categories = categories_of(navigate_dataset, containers=True, navigate=True)
    assert categories == ["Bowl", "CounterTop", "Fridge", "Sink"]  # and every category a label walks to
    walks = build(navigate_dataset, "train", categories, containers=True, navigate=True)
    vocabulary = Categories(categories)
    walked = walks.kind == NAVIGATE
    assert walked.sum() == 16 and (walks.marker[walked] == -1).all()  # two per train episode
    assert sorted(set(walks.container[walked].tolist())) == [vocabulary.index("CounterTop"), vocabulary.index("Sink")]
    assert "kind_navigate" not in walks.dropped
    without = build(navigate_dataset, "train", categories, containers=True)
    assert _label_drops(without) == {"foreign_interaction": 8, "kind_navigate": 16}
    mine, theirs = _rows(without, np.ones(len(without), dtype=bool)), _rows(walks, ~walked)
    for name in mine:
        assert np.array_equal(mine[name], theirs[name]), name
    outside = build(navigate_dataset, "train", ["Bowl", "Fridge"], containers=True, navigate=True)
    assert _label_drops(outside)["destination_not_in_vocabulary"] == 16


def _far(sample: dict) -> dict:
    """Step 0's target 3 m away (beyond reach, still on the map and out of view); step 7's too, but
    labelled by the search teacher."""
    if sample["stream"] == "A" and sample["step"] in (0, 7):
        sample["meta"]["facts"]["distance_m"] = 3.0
        if sample["step"] == 7:
            sample["meta"]["label_source"] = "explorer"
    return sample


def test_walk_to_mapped_turns_the_experts_label_of_a_far_mapped_target_into_a_walk_to_it(navigate_dataset, tmp_path):
    from step_plugins.lite.features import MARKER, NAVIGATE, Categories
    from step_plugins.lite.train_params import LiteTrainRecipe

    far = rewritten(navigate_dataset, tmp_path / "far", _far)
    categories = ["Bowl", "CounterTop", "Fridge", "Sink"]
    plain = build(far, "train", categories, containers=True, navigate=True)
    walks = build(far, "train", categories, containers=True, navigate=True, walk_to_mapped=True)
    changed = plain.kind != walks.kind
    assert changed.sum() == 8  # step 0 of each train episode; step 7 is the search teacher's
    assert (plain.kind[changed] == MARKER).all() and (walks.kind[changed] == NAVIGATE).all()
    assert (walks.container[changed] == Categories(categories).index("Bowl")).all() and (walks.marker[changed] == -1).all()
    assert (walks.container[~changed] == plain.container[~changed]).all()
    with pytest.raises(ValueError, match="walk_to_mapped needs model.navigate"):
        LiteTrainRecipe.model_validate({"trainer": "step_lite", "name": "t", "data": {"dataset": "d", "walk_to_mapped": True},
                                        "model": {"containers": True}})


def test_the_decisions_before_each_sample_of_its_subgoal_are_replayed_from_the_trajectory():
    from types import SimpleNamespace

    from step_plugins.lite.dataset import subgoal_decisions

    trajectory = [("a", 0), ("a", 0), ("a", 0), ("a", 1), ("a", 1), ("b", 1), ("b", 2), ("b", 2), ("b", 2), ("b", 2)]
    samples = [SimpleNamespace(episode_id=e, subgoal_index=i) for e, i in trajectory]
    assert subgoal_decisions(samples) == [0, 1, 2, 0, 1, 0, 0, 1, 2, 3]


def test_the_subgoal_age_is_in_the_arrays_and_in_the_fingerprint_only_of_a_network_that_reads_it(lite_dataset):
    from step_plugins.lite.features import subgoal_age
    from step_plugins.lite.provenance import arrays_sha256

    arrays = build(lite_dataset, "train", CATEGORIES)
    ages = arrays.inputs["age"][:, 0]
    firsts = [0] + [i for i in range(1, len(ages)) if arrays.episode[i] != arrays.episode[i - 1]]
    assert (ages[firsts] == 0).all() and ages.max() >= subgoal_age(2)
    older = LiteArrays(**{**vars(arrays), "inputs": {**arrays.inputs, "age": np.zeros_like(arrays.inputs["age"])}})
    assert arrays_sha256(older) == arrays_sha256(arrays)  # a network without the input: the fingerprint of before
    assert arrays_sha256(older, ["age"]) != arrays_sha256(arrays, ["age"])


def test_the_search_decisions_count_only_while_the_object_is_not_known_and_are_none_once_it_is():
    from types import SimpleNamespace

    from step_plugins.lite.dataset import search_decisions

    trajectory = [("a", 0, False), ("a", 0, False), ("a", 0, True), ("a", 0, False), ("a", 1, False), ("b", 1, True),
                  ("b", 1, False)]
    samples = [SimpleNamespace(episode_id=e, subgoal_index=i, meta={"facts": {"known": k}}) for e, i, k in trajectory]
    assert search_decisions(samples) == [0, 1, None, 2, 0, None, 0]


def test_the_categories_walked_to_and_opened_before_each_sample_of_its_subgoal_are_replayed_from_what_was_done():
    from types import SimpleNamespace

    from step_plugins.lite.dataset import subgoal_memories

    walk = {"kind": "navigate", "target": "Fridge"}
    opening = {"kind": "interaction", "action": "OpenObject", "target": "Fridge"}
    trajectory = [
        ("a", 0, None, walk),  # the expert's label is what was done
        ("a", 0, {"kind": "marker", "marker_id": 3}, walk),  # the learner acted: its decision counts, not the label
        ("a", 0, opening, {"kind": "stop"}),
        ("a", 0, {"kind": "navigate", "target": "Sink"}, None),
        ("a", 1, None, {"kind": "navigate", "target": "Sink"}),  # a new subgoal starts afresh
        ("b", 1, None, None),
    ]
    samples = [SimpleNamespace(episode_id=e, subgoal_index=i, meta={"acted": acted} if acted else {}, label=label)
               for e, i, acted, label in trajectory]
    memories = [(sorted(m.walked), sorted(m.opened)) for m in subgoal_memories(samples)]
    assert memories == [([], []), (["Fridge"], []), (["Fridge"], []), (["Fridge"], ["Fridge"]), ([], []), ([], [])]


def test_the_subgoal_memory_is_in_the_arrays_and_in_the_fingerprint_only_of_a_network_that_reads_it(lite_dataset):
    from step_plugins.lite.provenance import arrays_sha256

    arrays = build(lite_dataset, "train", CATEGORIES)
    assert arrays.inputs["subgoal_memory"].shape == (len(arrays.kind), 2, len(CATEGORIES) + 1)
    marked = arrays.inputs["subgoal_memory"].copy()
    marked[:, 0, 1] = 1
    older = LiteArrays(**{**vars(arrays), "inputs": {**arrays.inputs, "subgoal_memory": marked}})
    assert arrays_sha256(older) == arrays_sha256(arrays)
    assert arrays_sha256(older, ["subgoal_memory"]) != arrays_sha256(arrays, ["subgoal_memory"])


def test_the_camera_tilt_is_in_the_arrays_and_in_the_fingerprint_only_of_a_network_that_reads_it(lite_dataset):
    from step_plugins.lite.features import TILT_RANGE
    from step_plugins.lite.provenance import arrays_sha256

    arrays = build(lite_dataset, "train", CATEGORIES)
    assert (arrays.inputs["tilt"] == TILT_RANGE).all()  # the synthetic histories hold no looks
    tilted = LiteArrays(**{**vars(arrays), "inputs": {**arrays.inputs, "tilt": arrays.inputs["tilt"] - 1}})
    assert arrays_sha256(tilted) == arrays_sha256(arrays)
    assert arrays_sha256(tilted, ["tilt"]) != arrays_sha256(arrays, ["tilt"])
