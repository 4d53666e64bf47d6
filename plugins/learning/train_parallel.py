"""Where the model runs: the autocast precision, and the DDP or FSDP wrapping over processes.

``precision: auto`` is bf16 autocast (fp32 master weights) on CUDA and fp32 on CPU; ``bf16`` on
CPU is refused. ``distributed: ddp`` wraps the model in DistributedDataParallel
(``find_unused_parameters`` on, since a text-only batch leaves the projector without gradient);
``distributed: fsdp`` shards it with ``torch.distributed.fsdp.fully_shard`` per decoder layer.
"""

from __future__ import annotations

import logging

import torch
from torch import nn

from step_framework.errors import UserError
from step_framework.recipe import LoadedRecipe

from .train_dist import Dist
from .train_params import TrainRecipe

log = logging.getLogger(__name__)


def resolve_precision(recipe: TrainRecipe, loaded: LoadedRecipe, device: torch.device) -> torch.dtype | None:
    """The autocast dtype (None: fp32)."""
    cuda = device.type == "cuda"
    if recipe.precision == "bf16" and not cuda:
        raise UserError(f"{loaded.origin_of(('precision',))}: precision: bf16 needs a CUDA device, and torch sees "
                        "none", hint="use precision=fp32 (or auto) on CPU")
    if recipe.precision == "auto":
        return torch.bfloat16 if cuda else None
    return torch.bfloat16 if recipe.precision == "bf16" else None


def sharded(recipe: TrainRecipe, procs: Dist) -> bool:
    """Whether the model is sharded with FSDP (several processes and ``distributed: fsdp``)."""
    return recipe.distributed == "fsdp" and procs.world > 1


def unwrap(model: nn.Module) -> nn.Module:
    """The model inside a DDP wrapper (an FSDP model is its own module)."""
    return model.module if isinstance(model, nn.parallel.DistributedDataParallel) else model


def enable_checkpointing(model: nn.Module, recipe: TrainRecipe, procs: Dist) -> None:
    """Gradient checkpointing on CUDA when the recipe asks; on CPU a log line says it is ignored."""
    if not recipe.gradient_checkpointing:
        return
    if procs.device.type == "cuda":
        unwrap(model).gradient_checkpointing_enable(gradient_checkpointing_kwargs={"use_reentrant": False})
    elif procs.main:
        log.warning("gradient_checkpointing is ignored on CPU (it saves GPU memory, at a compute cost)")


def wrap(model: nn.Module, recipe: TrainRecipe, procs: Dist, autocast: torch.dtype | None) -> nn.Module:
    """The model on this process's device, wrapped for DDP or sharded for FSDP when there are several."""
    model.to(procs.device)
    if procs.world == 1:
        return model
    if recipe.distributed == "fsdp":
        from torch.distributed.fsdp import MixedPrecisionPolicy, fully_shard

        policy = MixedPrecisionPolicy(param_dtype=autocast, reduce_dtype=torch.float32) if autocast else None
        kwargs = {"mp_policy": policy} if policy else {}
        for module in model.modules():
            if type(module).__name__.endswith("DecoderLayer"):
                fully_shard(module, **kwargs)
        fully_shard(model, **kwargs)
        return model
    ids = [procs.device.index] if procs.device.type == "cuda" else None
    return nn.parallel.DistributedDataParallel(model, device_ids=ids, find_unused_parameters=True)
