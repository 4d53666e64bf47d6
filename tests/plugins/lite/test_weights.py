"""The shipped STEP-lite weights: present, small, the hash the code expects, and deciding on a
fixed input exactly as recorded when they were shipped (``python tests/plugins/lite/test_weights.py``
records it again, after retraining)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from step_framework.types import Decision, Subgoal
from step_plugins.lite.features import MAX_MARKERS, Categories, encode
from step_plugins.lite.planner import batch_of
from step_plugins.lite.weights import SHIPPED, SHIPPED_SHA256, load, sha256
from step_plugins.vlm.pointing import PromptPoints

RECORDED = Path(__file__).with_name("shipped_decisions.json")


def fixed_inputs(categories: list[str]) -> list[dict[str, torch.Tensor]]:
    """Eight seeded inputs: blocky images, 12 markers, labels of two subgoal categories."""
    rng = np.random.default_rng(2026)
    vocabulary = Categories(categories)
    out = []
    for i in range(8):
        view = rng.integers(0, 256, (12, 16, 3), dtype=np.uint8).repeat(20, 0).repeat(20, 1)
        world = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8).repeat(20, 0).repeat(20, 1)[:, :630]
        ids = list(range(1, 13))
        points = PromptPoints(
            view_size=(320, 240), map_size=(630, 480),
            view_markers={m: (float(rng.uniform(0, 320)), float(rng.uniform(120, 240))) for m in ids},
            map_markers={m: (float(rng.uniform(120, 360)), float(rng.uniform(120, 360))) for m in ids},
            map_labels=((categories[i % len(categories)], float(rng.uniform(0, 480)), float(rng.uniform(0, 480))),),
            map_agent=(239.5, 239.5),
        )
        subgoal = Subgoal(("navigate", "pickup", "put", "open")[i % 4], categories[i % len(categories)],
                          categories[(i + 1) % len(categories)])
        history = [Decision(kind="marker", marker_id=3), Decision(kind="base_action", action="RotateRight")]
        encoded = encode(view, world, points, vocabulary, subgoal, None if i % 2 else "Apple", history[: i % 3])
        assert (encoded.marker_ids >= 0).sum() == 12 < MAX_MARKERS
        out.append(batch_of(encoded))
    return out


def decisions(model: torch.nn.Module) -> list[dict]:
    with torch.no_grad():
        rows = []
        for batch in fixed_inputs(model.config.categories):
            out = model(batch)
            rows.append({"choice": int(out["kind"][0].argmax()), "marker_row": int(out["markers"][0].argmax()),
                         "kind_logits": [round(float(x), 4) for x in out["kind"][0]]})
    return rows


def test_the_shipped_weights_are_small_and_have_the_recorded_hash():
    assert SHIPPED.is_file(), "plugins/lite/weights/step-lite.safetensors is missing"
    assert SHIPPED.stat().st_size <= 20 * 1024 * 1024
    assert sha256(SHIPPED) == SHIPPED_SHA256


def test_the_shipped_weights_decide_on_fixed_inputs_exactly_as_recorded():
    model = load()
    recorded = json.loads(RECORDED.read_text())
    assert recorded["sha256"] == SHIPPED_SHA256
    now = decisions(model)
    for got, want in zip(now, recorded["decisions"], strict=True):
        assert (got["choice"], got["marker_row"]) == (want["choice"], want["marker_row"])
        assert np.allclose(got["kind_logits"], want["kind_logits"], atol=1e-3)


if __name__ == "__main__":  # record after retraining the shipped weights
    RECORDED.write_text(json.dumps({"sha256": sha256(SHIPPED), "decisions": decisions(load(SHIPPED))}, indent=1) + "\n")
    sys.stdout.write(f"recorded {RECORDED}\n")
