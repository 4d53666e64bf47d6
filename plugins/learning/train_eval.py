"""Evaluation during training: held-out loss, and label accuracy of greedy answers.

Each process takes every W-th sample. Label accuracy needs generation on one rank and is
skipped under FSDP.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import torch
from torch import nn

from .encode import IGNORE_INDEX, IMAGE_KEYS
from .train_data import Encoded
from .train_dist import Dist
from .train_loss import summed_loss
from .train_params import TrainRecipe
from .train_parallel import sharded, unwrap


def evaluate(model: nn.Module, samples: list[tuple[Path, Any]], data: Encoded, collate: Any, recipe: TrainRecipe,
             procs: Dist, autocast: torch.dtype | None) -> dict[str, Any]:
    """Held-out loss over the first ``eval.samples`` and label accuracy over the first ``eval.generate``
    Stream A samples, each process taking every W-th one."""
    net = unwrap(model)
    was_training = net.training
    net.eval()
    loss, count = _eval_loss(model if recipe.distributed == "fsdp" else net, data, collate, recipe, procs, autocast)
    right = asked = 0.0
    if not sharded(recipe, procs) and recipe.eval.generate:
        right, asked = _label_accuracy(net, samples, data, recipe, procs, autocast)
    loss, count, right, asked = procs.all_sum([loss, count, right, asked])
    if was_training:
        net.train()
    return {"loss": loss / count if count else None, "eval_tokens": int(count),
            "accuracy": right / asked if asked else None, "generated": int(asked)}


def _eval_loss(model: nn.Module, data: Encoded, collate: Any, recipe: TrainRecipe, procs: Dist,
               autocast: torch.dtype | None) -> tuple[float, float]:
    """(summed loss, supervised tokens) of this rank's share of the first ``eval.samples``."""
    loss = count = 0.0
    n_loss = min(recipe.eval.samples, len(data))
    # every rank runs the same number of forward passes (FSDP needs it); padding ones weigh 0
    per_rank = math.ceil(n_loss / procs.world)
    with torch.no_grad():
        for k in range(0, per_rank, recipe.batch_size):
            picks = [(k + j) * procs.world + procs.rank for j in range(min(recipe.batch_size, per_rank - k))]
            real = [i for i in picks if i < n_loss]
            batch = collate([data[i if i < n_loss else 0] for i in picks])
            if len(real) < len(picks):
                batch["labels"][len(real):] = IGNORE_INDEX
            summed, tokens = summed_loss(model, batch, autocast, procs.device)
            loss += float(summed)
            count += tokens
    return loss, count


def _label_accuracy(net: nn.Module, samples: list[tuple[Path, Any]], data: Encoded, recipe: TrainRecipe,
                    procs: Dist, autocast: torch.dtype | None) -> tuple[float, float]:
    """(right, asked) of greedy answers to this rank's share of the first ``eval.generate`` labelled samples."""
    from step_framework.types import Decision
    from step_plugins.data.samples import same_decision
    from step_plugins.vlm.parser import parse_decision

    e = recipe.eval
    right = asked = 0.0
    stream_a = [i for i, (_, s) in enumerate(samples) if s.label is not None][: e.generate]
    categories = sorted({s.label["target"] for _, s in samples if s.label and s.label.get("target")})
    tokenizer = data.processor.tokenizer
    with torch.no_grad():
        for i in stream_a[procs.rank::procs.world]:
            encoded = data[i]
            cut = int((encoded["labels"] != IGNORE_INDEX).nonzero()[0])
            inputs = {k: (v if k in IMAGE_KEYS else v[None, :cut]) for k, v in encoded.items() if k != "labels"}
            inputs = {k: v.to(procs.device) for k, v in inputs.items()}
            with torch.autocast(procs.device.type, dtype=autocast, enabled=autocast is not None):
                out = net.generate(**inputs, max_new_tokens=e.max_new_tokens, do_sample=False,
                                   temperature=None, top_p=None, top_k=None,
                                   pad_token_id=tokenizer.pad_token_id)
            text = tokenizer.decode(out[0, cut:], skip_special_tokens=True)
            reply = parse_decision(text, categories)
            right += float(same_decision(reply.decision, Decision.from_dict(samples[i][1].label)))
            asked += 1
    return right, asked
