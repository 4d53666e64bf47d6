"""Declares the ``trainer`` kind and registers ``step-train``'s ``vlm`` trainer (torch is imported
only when a run builds it)."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.kinds import KindRegistry
from step_framework.registry import StageRegistry
from step_framework.training import Trainer

from .train_params import TrainRecipe


@hookimpl
def step_register_kinds(kinds: KindRegistry) -> None:
    """``trainer``: what ``step-train`` runs (:class:`step_framework.training.Trainer`); any plugin
    registers trainers of its own under it (STEP-lite's does)."""
    kinds.add("trainer", Trainer, summary="trains a model from a step-train recipe (its params are the recipe schema)")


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
