"""Training throughput of ``step-train`` on this machine: the tiny model and a ~100M one.

Builds each model (random weights, the real file layout), optionally as a STEP checkpoint, trains
``--steps`` optimiser steps on a dataset folder made by ``step-data`` and prints, per model,

    train model=<tiny|100m> params=<n> trained=<n> samples_per_s=<x> tokens_per_s=<x>
        tokens_per_sample=<x> step_s=<median seconds per step>

(medians over the steps after the first, which pays for loading). Tokens are the tiny tokenizer's
(about 2.7 characters per token), images at the tiny processor's resolution: the figures say
what this machine does per token, not what Qwen2.5-VL-7B's tokenizer would count.

    .venv/bin/python benchmarks/train.py --dataset data/stepcot [--steps 6] [--batch 4] [--step]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from step_plugins.learning.train_cli import main as step_train
from step_plugins.step_model.tiny import CONFIG_100M, build_tiny_qwen_vl

ROOT = Path(__file__).resolve().parent.parent
MODELS = {"tiny": {}, "100m": CONFIG_100M}


def _parameters(model: Path) -> dict[str, int]:
    """Total parameters and those the paper's freeze policy trains (everything but the encoders)."""
    import torch
    from transformers import AutoConfig

    from step_plugins.learning.train_freeze import VISION, group_of
    from step_plugins.learning.train_backbones import model_class

    model_type = AutoConfig.from_pretrained(model).model_type
    net = model_class(model_type).from_pretrained(model, dtype=torch.float32)
    total = sum(p.numel() for p in net.parameters())
    trained = sum(p.numel() for n, p in net.named_parameters() if group_of(n) != VISION)
    return {"total": total, "trained": trained}


def run(name: str, dataset: Path, steps: int, batch: int, step_checkpoint: bool, tmp: Path) -> str:
    dims = MODELS[name]
    model = build_tiny_qwen_vl(tmp / f"{name}-base", text=dims.get("text"), vision=dims.get("vision"))
    if step_checkpoint:
        from step_plugins.step_model.checkpoint import init_step_checkpoint

        model = init_step_checkpoint(model, tmp / f"{name}-step")
    out = tmp / f"{name}-run"
    code = step_train([str(ROOT / "recipes" / "train" / "tiny.yaml"), f"model={model}", f"data.datasets=[{dataset}]",
                       f"out_dir={out}", "-q", f"max_steps={steps}", f"batch_size={batch}", f"global_batch={batch}",
                       f"checkpoint_every={steps}", f"eval.every={steps}", "eval.samples=4", "eval.generate=0",
                       "save_model=false"])
    if code != 0:
        raise SystemExit(f"step-train failed for {name} (exit {code})")
    lines = [json.loads(x) for x in (out / "train.jsonl").read_text().splitlines()]
    train = [x for x in lines if x["kind"] == "train"][1:] or [x for x in lines if x["kind"] == "train"]
    seconds = statistics.median(x["seconds"] for x in train)
    samples = statistics.median(x["samples"] for x in train)
    tokens = statistics.median(x["tokens"] for x in train)
    params = _parameters(model)
    return (f"train model={name}{'-step' if step_checkpoint else ''} params={params.get('total', '?')} "
            f"trained={params.get('trained', '?')} samples_per_s={samples / seconds:.2f} "
            f"tokens_per_s={tokens / seconds:.0f} tokens_per_sample={tokens / samples:.0f} step_s={seconds:.2f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, required=True, help="a dataset folder made by step-data")
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--models", default="tiny,100m")
    parser.add_argument("--step", action="store_true", help="as STEP checkpoints (dual-stream) instead of stock")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.models.split(","):
            print(run(name, args.dataset, args.steps, args.batch, args.step, Path(tmp)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
