"""Does a STEP-lite retrain reproduce a reference run? (``scripts/lite_reproduce.py`` runs it.)

A retrain is compared with the reference's recorded metrics and weights:

* **exactly**: the sample counts (train, held-out, direction questions), what was dropped, the
  parameter count and the model config. These depend only on the data and the code; a
  difference means one of them is not the reference's.
* **within a tolerance**: the best held-out accuracy and each epoch's, in points. Tensors are
  not expected to match unless data, code, threads and machine all do: training amplifies a
  difference in the last bit of one sum into weights that differ by more than 1 (the issue saw
  1.47) and an accuracy that moves by about a point (47.9 against 47.1).
* **reported**: the largest tensor difference, and, where the reference recorded them
  (:mod:`.provenance`, in metrics.json: runs trained since it existed do), whether the encoded
  arrays and the code are the reference's, which says *what* differs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file

from .weights import header

#: Default tolerance on held-out accuracy, in points (see docs/step-lite.md, "Reproducing").
TOLERANCE_POINTS: float = 2.0
EXACT_KEYS: tuple[str, ...] = ("train_samples", "heldout_samples", "direction_samples", "dropped", "parameters")


@dataclass
class Comparison:
    """The outcome: ``ok`` when every exact check holds and every accuracy is within tolerance."""

    lines: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures

    def check(self, passed: bool, text: str) -> None:
        self.lines.append(("ok    " if passed else "DIFF  ") + text)
        if not passed:
            self.failures.append(text)

    def note(self, text: str) -> None:
        self.lines.append("note  " + text)


def eval_accuracies(metrics: dict[str, Any], metrics_path: Path) -> list[float] | None:
    """Per-epoch held-out accuracy: from metrics.json, else from the train.jsonl beside it."""
    if "eval_accuracy" in metrics:
        return [float(x) for x in metrics["eval_accuracy"]]
    log = metrics_path.with_name("train.jsonl")
    if not log.is_file():
        return None
    return [float(line["accuracy"]) for line in map(json.loads, log.read_text().splitlines()) if line.get("kind") == "eval"]


def tensor_differences(weights: Path, reference: Path) -> tuple[float, str, int]:
    """(largest absolute difference, the tensor it is in, how many tensors differ at all)."""
    a, b = load_file(str(weights)), load_file(str(reference))
    if a.keys() != b.keys():
        return float("inf"), "(different tensor names)", len(a.keys() ^ b.keys())
    worst, where, differ = 0.0, "", 0
    for name in sorted(a):
        if a[name].shape != b[name].shape:
            return float("inf"), name, len(a)
        if not torch.equal(a[name], b[name]):
            differ += 1
            d = float((a[name].double() - b[name].double()).abs().max())
            if d > worst:
                worst, where = d, name
    return worst, where, differ


def compare(metrics_path: Path, weights: Path, reference_metrics_path: Path, reference_weights: Path,
            tolerance_points: float = TOLERANCE_POINTS) -> Comparison:
    """Compare a run (its metrics.json and weights) with the reference's (see the module docstring)."""
    out = Comparison()
    metrics, reference = json.loads(metrics_path.read_text()), json.loads(reference_metrics_path.read_text())
    for key in EXACT_KEYS:
        out.check(metrics.get(key) == reference.get(key), f"{key}: {metrics.get(key)} (reference {reference.get(key)})")
    mine, theirs = header(weights), header(reference_weights)
    out.check(mine.get("config") == theirs.get("config"), "model config (categories, sizes, parts) is the reference's")
    best, ref_best = 100 * metrics["heldout"]["accuracy"], 100 * reference["heldout"]["accuracy"]
    out.check(abs(best - ref_best) <= tolerance_points,
              f"best held-out accuracy {best:.2f} (reference {ref_best:.2f}, tolerance ±{tolerance_points:g} points; "
              f"epoch {metrics.get('best_epoch')}, reference {reference.get('best_epoch')})")
    curve, ref_curve = eval_accuracies(metrics, metrics_path), eval_accuracies(reference, reference_metrics_path)
    if curve is not None and ref_curve is not None:
        out.check(len(curve) == len(ref_curve), f"epochs: {len(curve)} (reference {len(ref_curve)})")
        gaps = [abs(a - b) * 100 for a, b in zip(curve, ref_curve)]
        out.check(max(gaps, default=0.0) <= tolerance_points,
                  f"per-epoch held-out accuracy within ±{tolerance_points:g} points (largest gap {max(gaps, default=0):.2f})")
    else:
        out.note("no per-epoch held-out accuracies to compare")
    worst, where, differ = tensor_differences(weights, reference_weights)
    if differ == 0:
        out.note("tensors are bit-identical to the reference's")
    else:
        out.note(f"{differ} tensors differ; largest difference {worst:.4g} (in {where})")
    ref_prints, prints = reference.get("provenance"), metrics.get("provenance")
    if ref_prints is None:
        out.note("the reference recorded no fingerprints of its data or code (trained before they existed): "
                 "what differs cannot be told apart")
    elif prints is not None:
        for part in ("train", "heldout"):
            same = prints["arrays"].get(part) == ref_prints["arrays"].get(part)
            out.note(f"encoded {part} arrays: {_same(same)}")
        out.note(f"training code: {_same(prints['code'] == ref_prints['code'])}")
    threads, ref_threads = metrics.get("threads"), reference.get("threads")
    out.note(f"threads {threads} (reference {ref_threads}); device {metrics.get('device')} "
             f"(reference {reference.get('device')})")
    return out


def _same(same: bool) -> str:
    return "the same as the reference's" if same else "DIFFERENT from the reference's"
