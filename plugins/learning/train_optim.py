"""AdamW over the trained parameters, and its learning-rate schedule (warm-up, then cosine)."""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import nn

from step_framework.param_groups import weight_decay_groups

from .train_params import TrainRecipe


def no_decay(name: str, param: nn.Parameter) -> bool:
    """Biases, norms (anything below 2-D) and the boundary tokens take no weight decay."""
    return param.ndim < 2 or "boundary" in name


def make_optimizer(model: nn.Module, recipe: TrainRecipe) -> torch.optim.Optimizer:
    """AdamW with the recipe's settings over the parameters that train."""
    o = recipe.optimizer
    groups = weight_decay_groups(model.named_parameters(), o.weight_decay, exempt=no_decay)
    return torch.optim.AdamW(groups, lr=o.lr, betas=o.betas, eps=o.eps)


def lr_lambda(recipe: TrainRecipe, total: int) -> Callable[[int], float]:
    """The learning-rate factor after each number of steps done, for ``LambdaLR``."""
    s = recipe.schedule
    warmup = s.warmup_steps if s.warmup_steps is not None else int(math.ceil(s.warmup_ratio * total))

    def factor(step: int) -> float:  # ``step`` optimiser steps done; the lr of the next one
        if warmup and step < warmup:
            return (step + 1) / (warmup + 1)
        span = max(1, total - warmup)
        progress = min(1.0, (step - warmup) / span)
        return s.min_lr_ratio + (1 - s.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * progress))

    return factor


def make_schedule(optimizer: torch.optim.Optimizer, recipe: TrainRecipe, total: int) -> torch.optim.lr_scheduler.LambdaLR:
    """The recipe's schedule over ``total`` optimiser steps."""
    return torch.optim.lr_scheduler.LambdaLR(optimizer, lr_lambda(recipe, total))
