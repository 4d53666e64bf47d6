"""STEP-lite's speed: one planner decision (target: at most 30 ms on CPU) and training throughput.

Times, on a planner input of the size the SAPIEN recipes make (a 320x240 prompted view with 37
markers, a 630x480 Annotated Semantic Map with 16 labels): ``encode`` (prompt images to
arrays), ``forward`` (the network) and ``decide`` (the whole planner call, what the loop pays),
then one optimiser step of a training batch. Prints ``<part> median_ms=<x> p90_ms=<y>`` and
``train samples_per_s=<z>``.

    .venv/bin/python benchmarks/lite.py [--weights FILE] [--repeats 50] [--threads 1]
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np
import torch

from step_framework.types import (Decision, EpisodeSpec, MapLabel, Marker, Observation, PlannerInput, Pose2D, RenderedMap,
                                  Segmentation, Subgoal)
from step_plugins.lite.params import StepLiteParams
from step_plugins.lite.planner import StepLitePlanner, batch_of
from step_plugins.lite.train import _cot_loss, _decision_loss
from step_plugins.lite.weights import load
from timing import timed  # benchmarks/timing.py: the script folder is on sys.path



def planner_input() -> PlannerInput:
    rng = np.random.default_rng(0)

    def blocks(h: int, w: int) -> np.ndarray:  # flat-shaded regions, like a rendered frame
        cells = rng.integers(0, 256, (h // 20 + 1, w // 20 + 1, 3), dtype=np.uint8)
        return np.ascontiguousarray(cells.repeat(20, 0).repeat(20, 1)[:h, :w])

    view = blocks(240, 320)
    # a segmentation with the bowl and the floor, and depth, so that the planner measures what
    # its view shows (the sight input) as it does in an episode
    ids = np.full((240, 320), 1, np.int32)
    ids[160:, :] = 0
    ids[90:130, 140:200] = 2
    depth = np.where(ids == 2, 1.2, 3.0).astype(np.float32)
    k = np.array([[160.0, 0.0, 159.5], [0.0, 160.0, 119.5], [0.0, 0.0, 1.0]])
    camera = np.eye(4)
    camera[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    camera[:3, 3] = (2.0, 3.0, 1.5)
    observation = Observation(view, depth, k, camera, Pose2D(2.0, 3.0, 0.0))
    episode = EpisodeSpec("b", "pick_and_place_simple", "Put a bowl in the fridge.",
                          (Subgoal("navigate", "Bowl"), Subgoal("pickup", "Bowl")))
    markers = {i: Marker(i, (20.0 + 8 * i, 150.0 + 2 * i), (2.0 + 0.1 * i, 3.0 + 0.05 * i, 0.0)) for i in range(1, 38)}
    world_to_pixel = np.array([[40.0, 0.0, 160.0], [0.0, -40.0, 360.0], [0.0, 0.0, 1.0]])
    labels = [MapLabel(c, (30.0 * k, 25.0 * k), (30.0 * k, 25.0 * k - 10), (0, 0, 1, 1), (0.5 * k, 0.4 * k))
              for k, c in enumerate(["Bowl", "Fridge", "Sink", "CounterTop"] * 4, start=1)]
    return PlannerInput(
        instruction=episode.instruction, observation=observation, episode=episode, subgoal=episode.subgoals[0],
        subgoals=episode.subgoals, prompted_view=view, markers=markers,
        rendered_map=RenderedMap(blocks(480, 630), labels, world_to_pixel),
        history=[Decision(kind="marker", marker_id=3), Decision(kind="base_action", action="RotateRight")],
        segmentation=Segmentation(ids, ("Floor", "Wall", "Bowl"), ids == 0),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", default=None, help="a STEP-lite .safetensors file (default: the shipped one)")
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the planner's default is 1)")
    parser.add_argument("--batch", type=int, default=64, help="training batch size")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    model = load(args.weights)
    planner = StepLitePlanner(model, StepLiteParams(weights=args.weights, threads=args.threads))
    pi = planner_input()
    encoded = planner.encode(pi)
    batch = batch_of(encoded)
    with torch.no_grad():
        parts: list[tuple[str, Callable[[], object]]] = [
            ("encode", lambda: planner.encode(pi)),
            ("forward", lambda: model(batch)),
            ("decide", lambda: planner.decide(pi)),
        ]
        for name, fn in parts:
            median, p90 = timed(fn, args.repeats)
            print(f"{name} median_ms={median:.3f} p90_ms={p90:.3f}")
    model.train()
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-4)
    train_batch = {k: v.repeat(args.batch, *([1] * (v.dim() - 1))) for k, v in batch.items()}
    kind = torch.zeros(args.batch, dtype=torch.long)
    marker = torch.zeros(args.batch, dtype=torch.long)

    def step() -> None:
        out = model(train_batch)
        loss = _decision_loss(out, kind, marker) + _cot_loss(out, torch.ones(args.batch, 2, dtype=torch.long), kind)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()

    median, _ = timed(step, max(3, args.repeats // 10))
    print(f"train batch={args.batch} threads={args.threads} step_median_ms={median:.1f} "
          f"samples_per_s={args.batch / median * 1000.0:.1f}")


if __name__ == "__main__":
    main()
