"""Registers the ``step_lite`` planner and its ``step_lite`` trainer (torch is imported only when
a recipe builds one)."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import StageRegistry

from .params import StepLiteParams
from .train_params import LiteTrainRecipe


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Stages of step_plugins.lite."""
    registry.add(
        "planner",
        "step_lite",
        "step_plugins.lite.planner:make_step_lite_planner",
        params=StepLiteParams,
        summary="STEP-lite: a small two-stream network trained on STEP-CoT that points at markers (shipped weights)",
    )
    registry.add(
        "trainer",
        "step_lite",
        "step_plugins.lite.train:LiteTrainer",
        params=LiteTrainRecipe,
        summary="train STEP-lite from scratch on STEP-CoT data (step-train recipes/train/step-lite.yaml)",
    )
