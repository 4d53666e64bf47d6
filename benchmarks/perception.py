"""Per-frame cost of the perception stages on real SAPIEN frames.

320×240 RGB-D frames into a 5 cm, 480×480 map with 40 category channels; prints one line per
stage: ``<stage> median_ms=<x> p90_ms=<y>`` for ``gt`` (segmenter), ``som`` (markers),
``voxel`` (mapper update) and ``asm`` (map render). Targets: gt ≤ 1, som ≤ 2, voxel ≤ 2.5,
asm ≤ 10 ms.

Frames come from the ``sapien`` environment when it is installed (its first episode, walking
and turning), else from a furnished room rendered with SAPIEN directly
(:mod:`step_plugins.perception.sapien_room`). Rendering is not timed.

    .venv/bin/python benchmarks/perception.py [--frames 40] [--source auto|env|room] [--clock wall|cpu]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from step_framework.types import Action, Pose2D
from step_framework.vocabulary import Vocabulary
from step_plugins.perception import synthetic
from step_plugins.perception.asm import AsmRenderer
from step_plugins.perception.gt import GtSegmenter
from step_plugins.perception.params import AsmParams, SomParams, VoxelParams
from step_plugins.perception.som import SomPrompter
from step_plugins.perception.voxel import VoxelMapper

N_CATEGORIES = 40


def _room_frames(n: int):
    from step_plugins.perception.sapien_room import SapienRoom

    rng = np.random.default_rng(0)
    scene = synthetic.room(8.0)
    names = [f"Category{i:02d}" for i in range(N_CATEGORIES)]
    for i, name in enumerate(names):
        x, y = rng.uniform(-3.6, 3.2, size=2)
        w, d = rng.uniform(0.2, 0.8, size=2)
        h = rng.uniform(0.3, 1.8)
        scene.add((x, y, 0.0), (x + w, y + d, h), name)
    room = SapienRoom(scene)
    poses = [Pose2D(-2.0 + 0.1 * i, 0.05 * (i % 7), (i * 45.0) % 360) for i in range(n)]
    frames = [room.render(p) for p in poses]
    room.close()
    vocabulary = Vocabulary(("Floor", "Wall", *names), structural={"Floor", "Wall"}, traversable={"Floor"})
    return frames, vocabulary, "sapien_room"


def _env_frames(n: int):
    from step_framework.plugins import load_plugins
    from step_framework.stages import BuildContext

    spec = load_plugins().stages.get("environment", "sapien")
    env = spec.build(spec.params(), BuildContext(seed=0))
    try:
        episode = env.episodes()[0]
        frames = [env.reset(episode)]
        pattern = ["MoveAhead", "MoveAhead", "RotateLeft", "MoveAhead", "RotateRight", "RotateRight"]
        while len(frames) < n:
            frames.append(env.step(Action(pattern[len(frames) % len(pattern)])))
        return frames, env.vocabulary(), "sapien environment"
    finally:
        env.close()


def _stats(name: str, samples: list[float]) -> str:
    ms = np.asarray(samples) * 1e3
    return f"{name} median_ms={np.median(ms):.3f} p90_ms={np.percentile(ms, 90):.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=3, help="passes over the frames per stage")
    parser.add_argument("--source", choices=("auto", "env", "room"), default="auto")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="wall time, or this process's CPU time (steadier on a shared machine)")
    args = parser.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.process_time

    frames = None
    if args.source in ("auto", "env"):
        try:
            frames, vocabulary, source = _env_frames(args.frames)
        except Exception as exc:  # the environment plugin is optional here
            if args.source == "env":
                raise
            print(f"# sapien environment unavailable ({type(exc).__name__}: {exc}); using sapien_room")
    if frames is None:
        frames, vocabulary, source = _room_frames(args.frames)
    channels = tuple(c for c in vocabulary.categories if c not in vocabulary.structural)[:N_CATEGORIES]
    h, w = frames[0].depth.shape
    print(f"# {len(frames)} frames {w}x{h} from {source}; map 480x480 at 0.05 m, {len(channels)} categories; "
          f"{args.clock} clock, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")

    segmenter = GtSegmenter(vocabulary.categories, vocabulary.traversable)
    segmentations = [segmenter.segment(f) for f in frames]
    prompter = SomPrompter(SomParams())
    renderer = AsmRenderer(AsmParams(), vocabulary.large)
    times: dict[str, list[float]] = {"gt": [], "som": [], "voxel": [], "asm": []}
    for _ in range(args.repeat):
        mapper = VoxelMapper(VoxelParams(shape=(480, 480), resolution_m=0.05), channels,
                             vocabulary.structural, vocabulary.traversable)
        for frame, seg in zip(frames, segmentations):
            t0 = clock()
            segmenter.segment(frame)
            t1 = clock()
            prompter.prompt(frame, seg)
            t2 = clock()
            semantic_map = mapper.update(frame, seg)
            t3 = clock()
            renderer.render(semantic_map, focus=channels[:2])
            t4 = clock()
            times["gt"].append(t1 - t0)
            times["som"].append(t2 - t1)
            times["voxel"].append(t3 - t2)
            times["asm"].append(t4 - t3)
    for stage in ("gt", "som", "voxel", "asm"):
        print(_stats(stage, times[stage]))


if __name__ == "__main__":
    main()
