"""The environment caps lavapipe's rasterizer threads at the worker's budget (a fresh process each:
lavapipe reads the cap once per process)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from step_framework.threads import available_cores

SCRIPT = """
import os, sys
from step_framework.stages import BuildContext
from step_plugins.sapien_env.environment import build
from step_plugins.sapien_env.params import SapienEnvParams

env = build(SapienEnvParams(split="valid_unseen", episodes=1, episodes_dir=None), BuildContext(seed=0, threads=int(sys.argv[1])))
env.reset(env.episodes()[0])
names = [open(f"/proc/self/task/{t}/comm").read().strip() for t in os.listdir("/proc/self/task")]
print(sum(name.startswith("llvmpipe") for name in names), os.environ.get("LP_NUM_THREADS"))
env.close()
"""


def _rasterizer_threads(threads: int, **env: str) -> list[str]:
    environ = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"} | env
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(threads)], capture_output=True, text=True, env=environ,
                          timeout=300, check=True)
    return done.stdout.split()


@pytest.mark.skipif(available_cores() < 2 or not os.path.isdir("/proc/self/task"), reason="needs 2 cores and /proc")
def test_a_budget_below_the_cores_caps_lavapipe_threads():
    cores = available_cores()
    assert _rasterizer_threads(cores) == [str(cores), "None"]  # every core: lavapipe's own default, untouched
    assert _rasterizer_threads(1) == ["1", "1"]
    assert _rasterizer_threads(1, LP_NUM_THREADS="2") == ["2", "2"]  # the user's setting wins
