#!/usr/bin/env bash
# GPU readiness check, for the days a CUDA GPU is lent (never part of CI; a few minutes):
#   1. a short bf16 training run (gradient checkpointing on) of a ~100M-parameter STEP model on
#      STEP-CoT samples the data engine makes here, printing training tokens/s;
#   2. one planner episode with the trained checkpoint on the GPU, printing planner latency and
#      generated tokens/s;
#   3. the STEP model at the paper's size (7B, random weights in bf16): one Tab. 4 planner call
#      (1.5k tokens in with two images, 0.5k out) and a lora and a paper training step with
#      gradient checkpointing (scripts/gpu_real_size.py; what does not fit is named, not fatal).
#   bash scripts/gpu_check.sh [work_dir]
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-$(mktemp -d)}
py=.venv/bin/python
if ! $py -c 'import sys, torch; sys.exit(0 if torch.cuda.is_available() else 1)'; then
    echo "gpu_check: torch sees no CUDA device; nothing to check" >&2
    exit 2
fi
$py -c 'import torch; print("gpu:", torch.cuda.get_device_name(0), "| torch", torch.__version__)'

echo "== data: 2 expert episodes through the data engine"
.venv/bin/step-data recipes/data/stepcot.yaml environment.params.split=valid_seen run.episodes=2 run.workers=1 \
    "run.out_dir=$work/data" --overwrite -q | tail -4

echo "== a ~100M STEP checkpoint"
$py - "$work" <<'PY'
import sys
from pathlib import Path
from step_plugins.step_model.checkpoint import init_step_checkpoint
from step_plugins.step_model.tiny import CONFIG_100M, build_tiny_qwen_vl
work = Path(sys.argv[1])
if not (work / "step" / "config.json").exists():
    base = build_tiny_qwen_vl(work / "base", text=CONFIG_100M["text"], vision=CONFIG_100M["vision"])
    init_step_checkpoint(base, work / "step")
PY

echo "== bf16 training, 20 steps"
.venv/bin/step-train recipes/train/tiny.yaml "model=$work/step" "data.datasets=[$work/data]" "out_dir=$work/train" \
    precision=bf16 gradient_checkpointing=true max_steps=20 batch_size=8 global_batch=8 checkpoint_every=20 \
    eval.every=20 eval.samples=8 eval.generate=2 --overwrite -q
$py - "$work/train/train.jsonl" <<'PY'
import json, statistics, sys
steps = [json.loads(l) for l in open(sys.argv[1]) if '"train"' in l][1:]
print(f"train: median {statistics.median(s['tokens_per_s'] for s in steps):.0f} tokens/s, "
      f"{statistics.median(s['samples'] / s['seconds'] for s in steps):.1f} samples/s, "
      f"loss {steps[0]['loss']:.3f} -> {steps[-1]['loss']:.3f}")
PY

echo "== one planner episode on the GPU"
.venv/bin/step-run recipes/step-7b.yaml "planner.params.model=$work/train/model" planner.params.device=cuda \
    environment.params.split=valid_seen run.episodes=1 run.max_steps=60 "run.out_dir=$work/run" --overwrite -q | tail -3
$py - "$work/run/metrics.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
calls, latency_ms, out = m["planner_calls_mean"], m["planner_latency_ms_mean"], m["tokens_out_mean"]
print(f"planner: {calls:.0f} calls, {latency_ms / max(calls, 1):.0f} ms per call, "
      f"{out / max(latency_ms / 1000, 1e-9):.1f} generated tokens/s")
PY
echo "== STEP-7B at the paper's size (random weights, bf16)"
$py scripts/gpu_real_size.py --size 7b --device cuda
echo "gpu_check: done ($work)"
