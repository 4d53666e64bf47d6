"""Cost of the sapien environment on this machine.

Prints two lines:

* ``env_step median_ms=<x> p90_ms=<y>``: one ``env.step`` in a 4-room apartment at 320×240
  (state update, RGB-D + instance segmentation render, observation assembly); a walk that moves
  ahead when it can and turns or looks otherwise. Target on 2 cores: median ≤ 15 ms.
* ``scene_build median_ms=<x> p90_ms=<y>``: generating a 4-room layout and building its SAPIEN
  scene up to the first rendered frame (the process-wide first picture is paid once
  before timing, as the environment keeps its render context alive). Target ≤ 2 s.
* ``picture pack=<ours|stock> wall_ms=<x> cpu_ms=<y>``: one 320×240 picture of a 4-room
  apartment (render, readback, frame assembly) with our shader pack and with SAPIEN's stock
  "minimal" pack: two cameras in the same scenes, taking turns, so the machine's drift slows
  both alike; ``cpu_ms`` counts lavapipe's threads too. Frames must be byte-identical (exit 1).
* ``first_picture pack=<ours|stock> s=<x>``: a fresh process's first picture, which every
  worker pays once: with our shader pack and with SAPIEN's stock "minimal" pack, whose BRDF
  look-up table is built then (see ``step_plugins.sapien_env.shader``).

    .venv/bin/python benchmarks/env.py [--steps 300] [--scenes 10] [--pictures 60]
"""

from __future__ import annotations

import argparse
import hashlib
import random
import subprocess
import sys
import time

import numpy as np

from step_framework.types import Action
from step_plugins.sapien_env import layout, shader
from step_plugins.sapien_env.environment import SapienEnvironment
from step_plugins.sapien_env.params import SapienEnvParams
from step_plugins.sapien_env.scene import SceneRenderer, _keep_render_context_alive, add_camera
from step_plugins.sapien_env.splits import start_pose
from step_plugins.sapien_env.world import World


def _report(name: str, seconds: list[float]) -> None:
    ms = np.array(seconds) * 1000.0
    print(f"{name} median_ms={np.median(ms):.2f} p90_ms={np.percentile(ms, 90):.2f}")


def bench_step(steps: int) -> list[float]:
    params = SapienEnvParams(split="custom", episodes=1, seed_start=4242, rooms_min=4, rooms_max=4,
                             task_types=("objectnav",), episodes_dir=None)
    env = SapienEnvironment(params)
    env.reset(env.episodes()[0])
    rng = random.Random(0)
    times = []
    pitch_moves = ["LookDown", "LookUp"]
    for i in range(steps + 10):
        if i % 25 == 24:
            action = pitch_moves[(i // 25) % 2]
        elif rng.random() < 0.7:
            action = "MoveAhead"
        else:
            action = rng.choice(["RotateLeft", "RotateRight"])
        t0 = time.perf_counter()
        obs = env.step(Action(action))
        elapsed = time.perf_counter() - t0
        if not obs.last_action_success:
            env.step(Action("RotateLeft"))
        if i >= 10:  # warm-up
            times.append(elapsed)
    env.close()
    return times


def bench_build(scenes: int) -> list[float]:
    _keep_render_context_alive()
    times = []
    previous = None
    for k in range(scenes):
        t0 = time.perf_counter()
        lay = layout.generate(2_000_000 + k, 4)
        world = World.from_layout(lay, start_pose(lay, random.Random(k), 30.0))
        renderer = SceneRenderer(lay, 320, 240, 90.0)
        renderer.render(world)
        times.append(time.perf_counter() - t0)
        if previous is not None:
            previous.close()
        previous = renderer
    return times


def bench_packs(pictures: int, scenes: int = 3) -> dict[str, tuple[float, float]]:
    """Per pack, mean (wall, CPU) seconds of a picture, the packs taking turns in the same scenes."""
    _keep_render_context_alive()
    packs = {"ours": shader.shader_dir(), "stock": str(shader.STOCK)}
    spent = {name: [0.0, 0.0] for name in packs}
    digests = {name: hashlib.sha256() for name in packs}
    for k in range(scenes):
        lay = layout.generate(2_000_001 + k, 4)
        world = World.from_layout(lay, start_pose(lay, random.Random(k), 30.0))
        renderer = SceneRenderer(lay, 320, 240, 90.0)
        fovy = renderer.camera.fovy
        cameras = {}
        for name, folder in packs.items():
            cameras[name] = add_camera(renderer.scene, name, 320, 240, fovy, 0.03, 30.0, pack=folder)
            renderer.camera = cameras[name]
            renderer.render(world)  # warm-up (the stock pack builds its BRDF table here)
        for i in range(pictures):
            world.agent.heading = (world.agent.heading + 7.0) % 360.0
            for name in (list(packs) if i % 2 else list(packs)[::-1]):
                renderer.camera = cameras[name]
                wall, cpu = time.perf_counter(), time.process_time()
                frame = renderer.render(world)
                spent[name][0] += time.perf_counter() - wall
                spent[name][1] += time.process_time() - cpu
                for array in (frame.rgb, frame.depth, frame.instance_ids):
                    digests[name].update(array.tobytes())
        renderer.close()
    if len({d.hexdigest() for d in digests.values()}) != 1:
        sys.exit("the two packs rendered different frames")
    n = pictures * scenes
    return {name: (w / n, c / n) for name, (w, c) in spent.items()}


FIRST_PICTURE = """
import sys, time
from step_plugins.sapien_env import scene, shader
if sys.argv[1] == "stock":
    scene.shader_dir = lambda: str(shader.STOCK)
shader.shader_dir()  # derived (or found) before the clock starts
started = time.perf_counter()
scene._keep_render_context_alive()
print(time.perf_counter() - started)
"""


def bench_first_picture(pack: str) -> float:
    done = subprocess.run([sys.executable, "-c", FIRST_PICTURE, pack], capture_output=True, text=True, check=True)
    return float(done.stdout.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--pictures", type=int, default=60, help="pictures per pack and scene (3 scenes)")
    args = parser.parse_args()
    step_times = bench_step(args.steps)
    build_times = bench_build(args.scenes)
    _report("env_step", step_times)
    _report("scene_build", build_times)
    for name, (wall, cpu) in bench_packs(args.pictures).items():
        print(f"picture pack={name} wall_ms={wall * 1000:.2f} cpu_ms={cpu * 1000:.2f}")
    for pack in ("ours", "stock"):
        print(f"first_picture pack={pack} s={bench_first_picture(pack):.2f}")


if __name__ == "__main__":
    main()
