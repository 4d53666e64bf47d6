"""The checkpoints ``step-train`` can fine-tune: model class and sample encoder by ``model_type``.

A recipe's ``plugins:`` module may add an entry to :data:`BACKBONES` (or name its own encoder
with ``encoder:``) before the model is loaded.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

import torch
from torch import nn

from step_framework.errors import UserError
from step_framework.importing import import_attribute

from .train_params import TrainRecipe

#: model_type of a checkpoint -> (model class "module:attr", encoder module with encode_sample and collate).
BACKBONES: dict[str, tuple[str, str]] = {
    "qwen2_5_vl": ("transformers:Qwen2_5_VLForConditionalGeneration", "step_plugins.learning.encode"),
    "step_qwen2_5_vl": ("step_plugins.step_model.model:StepQwenVLForConditionalGeneration", "step_plugins.learning.encode"),
}


def model_class(model_type: str) -> Any:
    """The model class (with ``from_pretrained``) of checkpoints of ``model_type``."""
    return import_attribute(BACKBONES[model_type][0])


def encoder_for(model_type: str, override: str | None = None) -> ModuleType:
    """The module that encodes samples for a checkpoint of ``model_type`` (``override`` wins)."""
    name = override or (BACKBONES[model_type][1] if model_type in BACKBONES else None)
    if name is None:
        raise UserError(f"no encoder is known for checkpoints of model_type '{model_type}'",
                        hint=f"known: {', '.join(sorted(BACKBONES))}; or name a module with encoder=...")
    try:
        module = importlib.import_module(name)
    except ImportError as exc:
        raise UserError(f"encoder: cannot import {name}: {exc}") from exc
    if not (callable(getattr(module, "encode_sample", None)) and callable(getattr(module, "collate", None))):
        raise UserError(f"encoder: {name} has no encode_sample and collate functions")
    return module


def load_model(recipe: TrainRecipe) -> tuple[nn.Module, Any, str]:
    """(model, processor, model_type) of the recipe's checkpoint, in fp32 on the CPU."""
    from transformers import AutoConfig

    from step_plugins.step_model.processor import ImageOnlyQwenVLProcessor

    try:
        config = AutoConfig.from_pretrained(recipe.model, local_files_only=recipe.local_files_only)
    except (OSError, ValueError) as exc:
        raise UserError(f"model: cannot read the checkpoint '{recipe.model}': {exc}",
                        hint="name a folder with config.json, weights, tokenizer and processor files") from exc
    model_type = config.model_type
    if model_type not in BACKBONES:
        raise UserError(f"model: checkpoints of model_type '{model_type}' cannot be trained yet",
                        hint=f"known: {', '.join(sorted(BACKBONES))}")
    try:
        model = model_class(model_type).from_pretrained(recipe.model, dtype=torch.float32,
                                                        local_files_only=recipe.local_files_only)
        processor = ImageOnlyQwenVLProcessor.from_pretrained(recipe.model, local_files_only=recipe.local_files_only)
    except (OSError, ValueError) as exc:
        raise UserError(f"model: cannot load '{recipe.model}': {exc}") from exc
    if processor.chat_template is None and getattr(processor.tokenizer, "chat_template", None):
        processor.chat_template = processor.tokenizer.chat_template
    model.config.use_cache = False
    return model, processor, model_type
