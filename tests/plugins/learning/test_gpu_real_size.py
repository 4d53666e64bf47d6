"""scripts/gpu_real_size.py runs its whole path (planner call, lora and paper steps) on a tiny
model on the CPU, so that the day a GPU is lent the script at the paper's size is ready."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[3] / "scripts" / "gpu_real_size.py"


def test_the_script_times_a_call_and_both_training_steps_on_a_tiny_model():
    done = subprocess.run([sys.executable, str(SCRIPT), "--size", "tiny", "--device", "cpu", "--prompt-tokens", "40",
                           "--new-tokens", "6"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.splitlines()
    assert any(line.startswith("planner call:") and "40 tokens in, 6 out" in line for line in lines)
    assert any(line.startswith("train step (lora,") for line in lines)
    assert any(line.startswith("train step (paper,") for line in lines)
    assert lines[-1].startswith("Tab. 4 | STEP-tiny | cpu | tokens in 40 | tokens out 6 |")


def test_without_cuda_the_script_says_so_and_exits_2():
    done = subprocess.run([sys.executable, str(SCRIPT), "--size", "tiny", "--device", "cuda"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and "no CUDA device" in done.stderr
