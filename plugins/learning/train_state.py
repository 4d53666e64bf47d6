"""What a checkpoint saves of a run and restores into it, and the final model.

Under FSDP every rank gathers full state dicts and rank 0 writes them; every rank saves its own
RNG state. The files themselves are laid out by :mod:`step_plugins.learning.train_checkpoint`.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch import nn

from step_framework.errors import UserError

from . import train_checkpoint as ckpt
from .train_backbones import model_class
from .train_dist import Dist
from .train_params import TrainRecipe
from .train_parallel import unwrap


def _gathered(recipe: TrainRecipe) -> bool:
    return recipe.distributed == "fsdp" and dist.is_initialized()


def trainable_state(model: nn.Module, recipe: TrainRecipe) -> dict[str, torch.Tensor]:
    """The trained parameters only, on the CPU (the frozen ones come from the base checkpoint)."""
    if _gathered(recipe):
        from torch.distributed.checkpoint.state_dict import StateDictOptions, get_model_state_dict

        full = get_model_state_dict(model, options=StateDictOptions(full_state_dict=True, cpu_offload=True))
        names = {n for n, p in model.named_parameters() if p.requires_grad}
        return {k: v for k, v in full.items() if k in names}
    return {n: p.detach().cpu().clone() for n, p in unwrap(model).named_parameters() if p.requires_grad}


def optimizer_state(model: nn.Module, optimizer: torch.optim.Optimizer, recipe: TrainRecipe) -> dict[str, Any]:
    if _gathered(recipe):
        from torch.distributed.checkpoint.state_dict import StateDictOptions, get_optimizer_state_dict

        return get_optimizer_state_dict(model, optimizer,
                                        options=StateDictOptions(full_state_dict=True, cpu_offload=True))
    return optimizer.state_dict()


def restore(model: nn.Module, optimizer: torch.optim.Optimizer, recipe: TrainRecipe, saved: dict[str, Any]) -> None:
    """Put a checkpoint's trained parameters and optimiser state back."""
    if _gathered(recipe):
        from torch.distributed.checkpoint.state_dict import (StateDictOptions, set_model_state_dict,
                                                             set_optimizer_state_dict)

        options = StateDictOptions(full_state_dict=True, strict=False)
        set_model_state_dict(model, saved["trainable"], options=options)
        set_optimizer_state_dict(model, optimizer, saved["optimizer"], options=options)
        return
    params = dict(unwrap(model).named_parameters())
    missing = [n for n in saved["trainable"] if n not in params]
    if missing:
        raise UserError(f"the checkpoint holds parameters this model lacks: {missing[:3]}",
                        hint="resume with the recipe the run was started with")
    with torch.no_grad():
        for name, value in saved["trainable"].items():
            params[name].copy_(value)
    optimizer.load_state_dict(saved["optimizer"])


def resume(run_dir: Path, model: nn.Module, optimizer: torch.optim.Optimizer, scheduler: Any, recipe: TrainRecipe,
           procs: Dist) -> int:
    """Restore the run folder's newest checkpoint (model, optimiser, schedule, this rank's RNG);
    returns the optimiser steps it had done (0 without one)."""
    latest = ckpt.latest(run_dir)
    if latest is None:
        return 0
    saved = ckpt.load(latest, procs.rank)
    restore(model, optimizer, recipe, saved)
    scheduler.load_state_dict(saved["scheduler"])
    if saved["rng"] is not None:
        ckpt.set_rng_state(saved["rng"])
    return int(saved["state"]["step"])


def save_checkpoint(model: nn.Module, optimizer: torch.optim.Optimizer, scheduler: Any, recipe: TrainRecipe,
                    procs: Dist, run_dir: Path, step: int) -> None:
    """Write a checkpoint of step ``step`` (staged, then published whole by rank 0)."""
    trainable = trainable_state(model, recipe)
    optim = optimizer_state(model, optimizer, recipe)
    tmp = ckpt.staging(run_dir, step)
    if procs.main:
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
    procs.barrier()
    ckpt.save_rank_state(tmp, procs.rank)
    if procs.main:
        ckpt.save_main_state(tmp, trainable, optim, scheduler.state_dict(), {"step": step, "world_size": procs.world})
    procs.barrier()
    if procs.main:
        ckpt.publish(run_dir, step, recipe.keep_checkpoints)
    procs.barrier()


def save_model(model: nn.Module, processor: Any, out: Path, recipe: TrainRecipe, procs: Dist) -> None:
    """The trained model (LoRA merged into the LLM) and its processor, loadable by the qwen_vl planner
    (under FSDP every rank gathers the full state dict and rank 0 writes it)."""
    if _gathered(recipe):
        from torch.distributed.checkpoint.state_dict import StateDictOptions, get_model_state_dict

        full = get_model_state_dict(model, options=StateDictOptions(full_state_dict=True, cpu_offload=True))
        if procs.main:
            base = model_class(model.config.model_type).from_pretrained(
                recipe.model, dtype=torch.float32, local_files_only=recipe.local_files_only)
            base.load_state_dict(full)
            base.config.use_cache = True
            base.save_pretrained(out)
            processor.save_pretrained(out)
        return
    if not procs.main:
        return
    net = unwrap(model)
    if recipe.freeze.policy == "lora":
        net = net.merge_and_unload()
    net.config.use_cache = True
    net.save_pretrained(out)
    processor.save_pretrained(out)
