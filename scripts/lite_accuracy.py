"""Label accuracy of STEP-lite weights on a STEP-CoT dataset (both parts), with 95 % intervals.

The decision counts as right when the choice matches the label and, for a marker, the very
marker. Use it on a dataset made on layouts the weights never trained on:

    step-data recipes/data/stepcot.yaml environment.params.split=valid_unseen run.out_dir=data/stepcot-valid_unseen
    .venv/bin/python scripts/lite_accuracy.py data/stepcot-valid_unseen [--weights FILE] [--labels base]
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from step_framework.metrics import wilson_interval
from step_plugins.lite.dataset import build
from step_plugins.lite.features import CHOICES
from step_plugins.lite.train import correct_rows
from step_plugins.lite.weights import load


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--weights", default=None, help="a .safetensors file (default: the shipped weights)")
    parser.add_argument("--labels", choices=["all", "base"], default="all", help="base: the no-marker ablation's labels")
    args = parser.parse_args()
    model = load(args.weights)
    arrays = [build(args.dataset, part, model.config.categories, args.labels, model.config.containers)
              for part in ("train", "heldout")]
    right = np.concatenate([correct_rows(model, a, torch.device("cpu"))[0] for a in arrays])
    kinds = np.concatenate([a.kind for a in arrays])
    report = {"dataset": args.dataset, "weights": args.weights or "shipped", "n": int(len(right))}
    lo, hi = wilson_interval(int(right.sum()), len(right))
    report["accuracy"] = [round(float(right.mean()), 4), round(lo, 4), round(hi, 4)]
    for k in np.unique(kinds):
        sub = right[kinds == k]
        lo, hi = wilson_interval(int(sub.sum()), len(sub))
        report[CHOICES[k]] = {"n": int(len(sub)), "accuracy": [round(float(sub.mean()), 4), round(lo, 4), round(hi, 4)]}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
