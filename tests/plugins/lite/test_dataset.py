"""STEP-lite's arrays from a dataset folder: read from the sample records' fields, in both formats."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from step_plugins.lite.dataset import LiteArrays, build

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
