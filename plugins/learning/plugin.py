"""Registers ``step-train``'s ``vlm`` trainer (torch is imported only when a run builds it)."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import StageRegistry

from .train_params import TrainRecipe


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Trainers of step_plugins.learning."""
    registry.add(
        "trainer",
        "vlm",
        "step_plugins.learning.trainer:VlmTrainer",
        params=TrainRecipe,
        summary="fine-tune a Qwen2.5-VL or STEP checkpoint on STEP-CoT data (DDP/FSDP under torchrun, LoRA)",
    )
