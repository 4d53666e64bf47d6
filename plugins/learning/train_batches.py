"""Which samples each optimiser step and each process take.

Per optimiser step ``s`` the global batch is samples ``s·G … s·G+G-1`` of the epoch's
permutation (seeded by ``seed`` and the epoch; a partial last batch is dropped, and the next
epoch reshuffles). Rank ``r`` of ``W`` takes the ``r``-th contiguous ``G/W`` of them and runs
them as ``G/(batch_size·W)`` micro-batches.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import torch

from step_framework.errors import UserError
from step_framework.recipe import LoadedRecipe

from .train_params import TrainRecipe


@dataclass(frozen=True)
class Plan:
    """How optimiser steps map to samples."""

    samples: int
    global_batch: int
    batch_size: int
    world: int
    seed: int
    total_steps: int

    @property
    def steps_per_epoch(self) -> int:
        return self.samples // self.global_batch

    @property
    def accumulation(self) -> int:
        return self.global_batch // (self.batch_size * self.world)

    def step_indices(self, step: int, rank: int) -> list[list[int]]:
        """The micro-batches (sample indices) rank ``rank`` runs for optimiser step ``step``."""
        epoch, within = divmod(step, self.steps_per_epoch)
        order = torch.randperm(self.samples, generator=torch.Generator().manual_seed(self.seed * 100003 + epoch))
        share = self.global_batch // self.world
        start = within * self.global_batch + rank * share
        mine = order[start:start + share].tolist()
        return [mine[i:i + self.batch_size] for i in range(0, share, self.batch_size)]


class StepSampler(torch.utils.data.Sampler):
    """Micro-batches of steps ``start … total-1`` for one rank, in order."""

    def __init__(self, plan: Plan, rank: int, start: int) -> None:
        self.plan, self.rank, self.start = plan, rank, start

    def __iter__(self) -> Iterator[list[int]]:
        for step in range(self.start, self.plan.total_steps):
            yield from self.plan.step_indices(step, self.rank)

    def __len__(self) -> int:
        return (self.plan.total_steps - self.start) * self.plan.accumulation


def make_plan(recipe: TrainRecipe, loaded: LoadedRecipe, samples: int, world: int) -> Plan:
    """The recipe's plan over ``samples`` training samples and ``world`` processes."""
    g, b = recipe.global_batch, recipe.batch_size
    where = loaded.origin_of(("global_batch",))
    if g % (b * world):
        raise UserError(f"{where}: global_batch: {g} is not a multiple of batch_size × processes = {b} × {world}",
                        hint="choose a global_batch divisible by batch_size × world size")
    if samples < g:
        raise UserError(f"{where}: global_batch: {g} is more than the {samples} training samples",
                        hint="lower global_batch or add data")
    per_epoch = samples // g
    total = recipe.max_steps or max(1, round(recipe.epochs * per_epoch))
    return Plan(samples, g, b, world, recipe.seed, total)
