"""The ``vlm`` trainer as ``step-train`` finds it in the registry: fine-tunes a Qwen2.5-VL or
STEP checkpoint on STEP-CoT data (the loop is :mod:`step_plugins.learning.train_loop`)."""

from __future__ import annotations

from step_framework.stages import BuildContext
from step_framework.training import TrainOutcome, TrainRequest

from .train_params import TrainRecipe


class VlmTrainer:
    """Fine-tunes the recipe's checkpoint: DDP or FSDP under ``torchrun``, exact ``--resume``."""

    def __init__(self, recipe: TrainRecipe, context: BuildContext) -> None:
        self.recipe = recipe

    def train(self, request: TrainRequest) -> TrainOutcome:
        from .train_loop import train

        result = train(request.loaded, resume=request.resume, overwrite=request.overwrite,
                       show_progress=request.show_progress, argv=request.argv, stop_after=request.stop_after)
        if result.interrupted:
            return TrainOutcome(result.run_dir, (f"stopped after step {result.steps_done}/{result.total_steps}; "
                                                 f"continue with --resume ({result.run_dir})",), interrupted=True)
        summary = [f"run folder: {result.run_dir}"]
        if result.losses:
            summary.insert(0, f"trained {result.total_steps} steps: loss {result.losses[0]:.4f} -> "
                              f"{result.losses[-1]:.4f}")
        return TrainOutcome(result.run_dir, tuple(summary))
