"""The training loss: next-token cross-entropy over the supervised (labelled) tokens.

The loss of a step is the mean over every supervised token of the global batch: each
micro-batch's summed loss is divided by the global token count (summed over ranks before the
step), so one process and ``W`` processes compute the same loss and gradient, up to float
summation order.
"""

from __future__ import annotations

import torch
from torch import nn

from .encode import IGNORE_INDEX


def supervised_tokens(batch: dict[str, torch.Tensor]) -> int:
    """Tokens of ``batch`` the loss counts (labelled, and not the first of a row)."""
    return int((batch["labels"][:, 1:] != IGNORE_INDEX).sum())


def summed_loss(model: nn.Module, batch: dict[str, torch.Tensor], autocast: torch.dtype | None,
                device: torch.device) -> tuple[torch.Tensor, int]:
    """(summed next-token cross-entropy over supervised tokens, their count) of one batch."""
    labels = batch["labels"].to(device)
    inputs = {k: v.to(device) for k, v in batch.items() if k != "labels"}
    with torch.autocast(device.type, dtype=autocast, enabled=autocast is not None):
        logits = model(**inputs, use_cache=False).logits
    target = labels[:, 1:]
    loss = nn.functional.cross_entropy(logits[:, :-1].float().flatten(0, 1), target.flatten(),
                                       ignore_index=IGNORE_INDEX, reduction="sum")
    return loss, int((target != IGNORE_INDEX).sum())
