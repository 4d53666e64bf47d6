"""What one training step of the STEP model holds in memory, by freeze policy and precision.

The plan counts the state that stays resident through a step: the weights, a gradient for every
trained parameter, and AdamW's two moments per trained parameter. Activations are left out: they
depend on the batch, the sequence length and gradient checkpointing, and ``scripts/gpu_check.sh``
measures them on a GPU. Two precisions:

* ``fp32-master``: fp32 weights, gradients and moments. This is what ``step-train`` keeps with
  ``precision: fp32`` and with ``precision: bf16`` (bf16 autocast over fp32 master weights).
* ``bf16``: weights, gradients and moments in bf16, as a run with a bf16 parameter dtype keeps
  them (FSDP's or DeepSpeed's bf16 settings without fp32 master copies).

The trained parameters come from :func:`~step_plugins.learning.train_freeze.apply_freeze` on the
real module tree (LoRA adapters included), built on the meta device.
``python -m step_plugins.learning.train_memory`` prints the tables for 7B and 3B.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from step_plugins.step_model.sizes import PUBLISHED, build_on_meta, unique_parameters

from .train_freeze import apply_freeze
from .train_params import LoraConfig

POLICIES = ("paper", "lora", "frozen_llm")
#: Bytes per parameter: (weight, gradient, both AdamW moments together).
PRECISIONS: dict[str, tuple[int, int, int]] = {"fp32-master": (4, 4, 8), "bf16": (2, 2, 4)}
GIB = 1024 ** 3


@dataclass(frozen=True)
class MemoryRow:
    """The resident state of a training step under one policy and precision, in bytes."""

    policy: str
    precision: str
    parameters: int
    trained: int
    weights: int
    gradients: int
    optimizer: int

    @property
    def total(self) -> int:
        return self.weights + self.gradients + self.optimizer


def trained_parameters(size: str, policy: str, lora: LoraConfig | None = None) -> tuple[int, int]:
    """(all parameters, trained parameters) of the STEP model of ``size`` under ``policy``."""
    model = apply_freeze(build_on_meta(size), policy, lora or LoraConfig())
    trained = sum(p.numel() for p in model.parameters() if p.requires_grad)
    return unique_parameters(model), trained


def memory_plan(size: str, lora: LoraConfig | None = None) -> list[MemoryRow]:
    """One row per policy and precision for the STEP model of ``size``."""
    rows = []
    for policy in POLICIES:
        parameters, trained = trained_parameters(size, policy, lora)
        for precision, (weight, gradient, moments) in PRECISIONS.items():
            rows.append(MemoryRow(policy, precision, parameters, trained, parameters * weight,
                                  trained * gradient, trained * moments))
    return rows


def format_plan(size: str, rows: list[MemoryRow]) -> str:
    """The plan as a Markdown table (GiB)."""
    lines = [f"STEP model on Qwen2.5-VL-{size.upper()}: resident training state (no activations)", "",
             "| policy | precision | parameters | trained | weights | gradients | AdamW | total |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r.policy} | {r.precision} | {r.parameters / 1e9:.3f}B | {r.trained / 1e9:.3f}B | "
                     f"{r.weights / GIB:.1f} GiB | {r.gradients / GIB:.1f} GiB | {r.optimizer / GIB:.1f} GiB | "
                     f"{r.total / GIB:.1f} GiB |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m step_plugins.learning.train_memory [SIZE ...]``: print the plans (default 7b 3b)."""
    sizes = (sys.argv[1:] if argv is None else argv) or list(PUBLISHED)
    unknown = [s for s in sizes if s not in PUBLISHED]
    if unknown:
        print(f"error: unknown size(s) {', '.join(unknown)}; sizes are {', '.join(PUBLISHED)}", file=sys.stderr)
        return 2
    for size in sizes:
        print(format_plan(size, memory_plan(size)) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
