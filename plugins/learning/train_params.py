"""The schema of a ``step-train`` recipe (:class:`TrainRecipe`), loaded by the same machinery as
``step-run`` recipes (:func:`step_framework.recipe.load_recipe`): ``extends``, ``KEY.PATH=VALUE``
overrides, and every mistake reported as ``file: key: what`` with exit 2."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TrainData(_Section):
    """Which samples train and which evaluate."""

    datasets: list[str] = Field(min_length=1, description="dataset folders made by step-data (canonical JSONL)")
    train_part: Literal["train", "heldout"] = Field("train", description="the part that trains")
    eval_part: Literal["train", "heldout"] = Field("heldout", description="the part held-out loss and accuracy use")
    streams: list[Literal["A", "B"]] = Field(["A", "B"], min_length=1, description="STEP-CoT streams to train on")
    max_tokens: int | None = Field(None, ge=8, description="drop samples longer than this many tokens (none: keep all)")
    num_workers: int = Field(0, ge=0, description="DataLoader processes that encode samples (0: in the trainer)")


class FreezeConfig(_Section):
    """What trains (the table in :mod:`step_plugins.learning.train_freeze`)."""

    policy: Literal["paper", "lora", "frozen_llm"] = Field(
        "paper", description="paper: LLM + projectors + boundary tokens; lora: LoRA on the LLM + projectors + "
        "boundary tokens; frozen_llm: projectors + boundary tokens only. Vision encoders are always frozen")


class LoraConfig(_Section):
    """LoRA adapters on the LLM's linear layers (``freeze.policy: lora``), through peft."""

    r: int = Field(16, ge=1, description="rank")
    alpha: float = Field(32.0, gt=0, description="scaling numerator (scale = alpha / r)")
    dropout: float = Field(0.0, ge=0.0, lt=1.0, description="dropout on the adapter input")
    target_modules: list[str] = Field(
        ["q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj"], min_length=1,
        description="LLM linear layers that get adapters (names inside language_model only)")


class OptimizerConfig(_Section):
    """AdamW."""

    lr: float = Field(1e-5, gt=0, description="peak learning rate")
    weight_decay: float = Field(0.0, ge=0, description="decoupled weight decay (matrices only, not biases or norms)")
    betas: tuple[float, float] = Field((0.9, 0.999), description="Adam betas")
    eps: float = Field(1e-8, gt=0, description="Adam epsilon")
    max_grad_norm: float | None = Field(1.0, gt=0, description="clip the global gradient norm (null: no clipping)")

    @model_validator(mode="after")
    def _betas_in_range(self) -> OptimizerConfig:
        if not all(0.0 <= b < 1.0 for b in self.betas):
            raise ValueError(f"betas must lie in [0, 1), got {list(self.betas)}")
        return self


class ScheduleConfig(_Section):
    """Linear warm-up, then cosine decay to ``min_lr_ratio`` · lr at the last step."""

    warmup_steps: int | None = Field(None, ge=0, description="warm-up steps (overrides warmup_ratio)")
    warmup_ratio: float = Field(0.03, ge=0.0, lt=1.0, description="warm-up as a share of all steps")
    min_lr_ratio: float = Field(0.0, ge=0.0, le=1.0, description="the cosine's floor, as a share of lr")


class EvalConfig(_Section):
    """Evaluation on the held-out part during training."""

    every: int | None = Field(None, ge=1, description="evaluate every N optimiser steps (null: at the end only)")
    samples: int = Field(64, ge=0, description="held-out samples for the loss (first N)")
    generate: int = Field(8, ge=0, description="held-out Stream A samples answered greedily for label accuracy")
    max_new_tokens: int = Field(128, ge=1, description="generation budget per answer")


class TrainRecipe(_Section):
    """A ``step-train`` recipe (the VLM trainer; ``trainer: step_lite`` recipes are
    :class:`~step_plugins.lite.train_params.LiteTrainRecipe`)."""

    trainer: Literal["vlm"] = Field("vlm", description="vlm: fine-tune a Qwen2.5-VL / STEP checkpoint")
    name: str = Field(description="experiment name (default run folder runs/train/<name>)")
    seed: int = Field(0, description="seeds the data order and every random number generator")
    description: str = Field("", description="free text")
    plugins: list[str] = Field(default_factory=list, description="extra modules imported first (e.g. ones that "
                               "register a model or an encoder in step_plugins.learning.train_backbones.BACKBONES)")
    model: str = Field(description="checkpoint to fine-tune: a local folder or a hub id")
    local_files_only: bool = Field(True, description="never download: a hub id must already be in the local "
                                   "cache (`huggingface-cli download ID` first)")
    encoder: str | None = Field(None, description="module with encode_sample and collate (default: chosen by the "
                                "checkpoint's model_type)")
    data: TrainData = Field(description="the datasets, parts and streams")
    freeze: FreezeConfig = Field(default_factory=FreezeConfig, description="what trains")
    lora: LoraConfig = Field(default_factory=LoraConfig, description="LoRA adapters (freeze.policy: lora)")
    optimizer: OptimizerConfig = Field(default_factory=OptimizerConfig, description="AdamW settings")
    schedule: ScheduleConfig = Field(default_factory=ScheduleConfig, description="the learning-rate schedule")
    batch_size: int = Field(1, ge=1, description="samples per forward pass on each device")
    global_batch: int = Field(8, ge=1, description="samples per optimiser step, over all devices; gradient "
                              "accumulation = global_batch / (batch_size * world_size)")
    epochs: float = Field(1.0, gt=0, description="passes over the training samples (ignored when max_steps is set)")
    max_steps: int | None = Field(None, ge=1, description="optimiser steps in all (overrides epochs)")
    checkpoint_every: int | None = Field(None, ge=1, description="save a resumable checkpoint every N steps "
                                         "(null: at the end only)")
    keep_checkpoints: int = Field(2, ge=1, description="newest checkpoints kept")
    eval: EvalConfig = Field(default_factory=EvalConfig, description="held-out evaluation during training")
    precision: Literal["auto", "fp32", "bf16"] = Field(
        "auto", description="auto: bf16 autocast on CUDA, fp32 on CPU; bf16 on CPU is refused")
    gradient_checkpointing: bool = Field(False, description="recompute activations in backward (CUDA only; "
                                         "ignored with a log line on CPU)")
    distributed: Literal["ddp", "fsdp"] = Field("ddp", description="under torchrun: ddp (a full copy per device) "
                                                "or fsdp (parameters, gradients and optimiser state sharded)")
    save_model: bool = Field(True, description="write the trained model (LoRA merged) and processor to OUT/model")
    out_dir: str | None = Field(None, description="run folder (default runs/train/<name>)")

    @property
    def folder(self) -> Path:
        return Path(self.out_dir or f"runs/train/{self.name}")
