"""STEP-lite's arrays from a dataset folder: read from the sample records' fields, in both formats."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from step_plugins.lite.dataset import LiteArrays, build
from step_plugins.lite.features import CHOICES

from .conftest import as_step_cot_1

CATEGORIES = ["Bowl", "Sink"]


def _rewritten(source: Path, target: Path, change: Callable[[dict], dict]) -> Path:
    """A copy of the dataset ``source`` whose every sample went through ``change`` (images shared)."""
    (target / "data").mkdir(parents=True)
    (target / "images").symlink_to(source / "images")
    for shard in sorted((source / "data").glob("*.jsonl")):
        lines = [json.dumps(change(json.loads(line))) for line in shard.read_text().splitlines() if line]
        (target / "data" / shard.name).write_text("\n".join(lines) + "\n")
    return target


def _assert_same(a: LiteArrays, b: LiteArrays) -> None:
    assert a.inputs.keys() == b.inputs.keys()
    for name in a.inputs:
        assert np.array_equal(a.inputs[name], b.inputs[name]), name
    for name in ("kind", "marker", "known", "sector", "episode", "direction_row", "direction_heat", "direction_sector"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.dropped == b.dropped


def test_a_step_cot_1_dataset_gives_the_same_arrays(lite_dataset, tmp_path):
    old = _rewritten(lite_dataset, tmp_path / "v1", as_step_cot_1)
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
    moved = _rewritten(lite_dataset, tmp_path / "opaque", _opaque_and_map_first)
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
    left = build(_rewritten(lite_dataset, tmp_path / "left", named("RotateLeft")), "train", CATEGORIES, "base")
    assert markers > 0 and len(left) == len(everything)
    assert (left.kind[was_marker] == CHOICES.index("RotateLeft")).all()
    assert np.array_equal(left.kind[~was_marker], everything.kind[~was_marker])

    def explorer_at_even_steps(sample: dict) -> dict:
        if sample["stream"] == "A" and (sample.get("label") or {}).get("kind") == "marker":
            even = sample["step"] % 2 == 0
            sample["meta"]["expert_action"] = None if even else "MoveAhead"
        return sample

    mixed = build(_rewritten(lite_dataset, tmp_path / "mixed", explorer_at_even_steps), "train", CATEGORIES, "base")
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

    assert np.array_equal(build(_rewritten(lite_dataset, tmp_path / "old", forget), "train", CATEGORIES).inputs["plan"],
                          stored.inputs["plan"])
    unknown = build(_rewritten(lite_dataset, tmp_path / "bare", no_breakdown), "train", CATEGORIES).inputs["plan"]
    assert (unknown == 0).all()
