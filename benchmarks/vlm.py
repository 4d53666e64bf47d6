"""Overheads of the model-backed stages around the model itself, on tiny random checkpoints.

Times the parts that do not depend on model size — parsing an answer, building a prompt,
encoding the openai request (two PNG data URLs), the Qwen processor (chat template, image
patches, tokenizer) — and, for scale, a full ``decide`` and a ``grounded_sam`` segmentation on
the tiny models (CPU). Prints ``<part> median_ms=<x> p90_ms=<y>``.

    .venv/bin/python benchmarks/vlm.py [--repeats 30] [--size 300]
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from step_framework.stages import BuildContext
from step_framework.types import Decision, EpisodeSpec, Marker, Observation, PlannerInput, Pose2D, RenderedMap, Subgoal
from step_plugins.vlm import tiny
from step_plugins.vlm.grounded_sam import make_grounded_sam
from step_plugins.vlm.openai_http import chat_body
from step_plugins.vlm.params import GenerationParams, GroundedSAMParams, PromptParams, QwenVLPlannerParams
from step_plugins.vlm.parser import parse_decision
from step_plugins.vlm.planner import make_qwen_vl_planner
from step_plugins.vlm.prompts import build_prompt
from timing import timed  # benchmarks/timing.py: the script folder is on sys.path

ANSWER = (
    "Thought: The instruction asks me to put the apple in the fridge. On the map the fridge is "
    "up and to the left of me; in the view Marker 4 lies on the floor towards it, Marker 7 is "
    "closer to the counter top. I should walk to Marker 4.\nDecision: Marker 4"
)



def planner_input(size: int) -> PlannerInput:
    rng = np.random.default_rng(0)

    def blocks() -> np.ndarray:  # flat-shaded regions, like a rendered frame (noise would not compress)
        cells = rng.integers(0, 256, (size // 20 + 1, size // 20 + 1, 3), dtype=np.uint8)
        return np.ascontiguousarray(cells.repeat(20, 0).repeat(20, 1)[:size, :size])

    rgb = blocks()
    observation = Observation(rgb, np.ones((size, size), np.float32), np.eye(3), np.eye(4), Pose2D(0, 0, 0))
    episode = EpisodeSpec("b", "pick_and_place_simple", "Put an apple in the fridge.",
                          (Subgoal("navigate", "Apple"),))
    return PlannerInput(
        instruction=episode.instruction, observation=observation, episode=episode,
        subgoal=episode.subgoals[0], subgoals=episode.subgoals, prompted_view=rgb,
        markers={i: Marker(i, (i * 10.0, 200.0), (0.25 * i, 0.0, 0.0)) for i in range(20)},
        rendered_map=RenderedMap(blocks(), [], np.eye(3)),
        history=[Decision(kind="marker", marker_id=i) for i in range(8)],
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--size", type=int, default=300, help="view and map side in pixels")
    args = parser.parse_args()
    pi = planner_input(args.size)
    prompt = build_prompt(pi, PromptParams())
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        qwen = tiny.build_tiny_qwen_vl(root / "qwen")
        planner = make_qwen_vl_planner(
            QwenVLPlannerParams(model=str(qwen), generation=GenerationParams(max_new_tokens=32)), BuildContext(seed=0)
        )
        segmenter = make_grounded_sam(
            GroundedSAMParams(
                detector=str(tiny.build_tiny_grounding_dino(root / "gd")), sam=str(tiny.build_tiny_sam(root / "sam")),
                categories=["Apple", "Fridge", "CounterTop", "DiningTable", "Mug", "Bread", "Knife", "Sink"],
                box_threshold=0.0, text_threshold=0.0, max_detections=16,
            ),
            BuildContext(seed=0),
        )
        parts: list[tuple[str, Callable[[], object]]] = [
            ("parse_decision", lambda: parse_decision(ANSWER, ["Apple", "Fridge", "CounterTop"])),
            ("build_prompt", lambda: build_prompt(pi, PromptParams())),
            ("openai_request_body", lambda: chat_body(prompt, "m", GenerationParams(), 0)),
            ("qwen_processor", lambda: planner.backend.encode(prompt)),
            ("qwen_vl_tiny_decide", lambda: planner.decide(pi)),
            ("grounded_sam_tiny_segment", lambda: segmenter.segment(pi.observation)),
        ]
        for name, fn in parts:
            median, p90 = timed(fn, args.repeats)
            print(f"{name} median_ms={median:.3f} p90_ms={p90:.3f}")
        planner.close()


if __name__ == "__main__":
    main()
