"""The ``vlm`` trainer's loop: one process, or one per device under ``torchrun``.

Each optimiser step takes its samples from the plan (:mod:`~step_plugins.learning.train_batches`),
runs them as micro-batches and steps AdamW on the mean loss over the global batch's supervised
tokens (:mod:`~step_plugins.learning.train_loss`); evaluations and checkpoints follow at the
recipe's intervals and at the last step. Rank 0 writes the run folder: ``recipe.yaml``,
``provenance.json``, ``train.jsonl``, ``loss.png``, ``checkpoints/``, ``metrics.json`` and
``model/``. Device rules are in :mod:`~step_plugins.learning.train_parallel`.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from step_framework.errors import UserError
from step_framework.recipe import LoadedRecipe
from step_framework.seeding import seed_everything
from step_framework.train_log import CURVE_FILE, LOG_FILE, StepProgress, TrainFolder, TrainLog, plot_curve

from . import train_state
from .train_backbones import encoder_for, load_model
from .train_batches import Plan, StepSampler, make_plan
from .train_checkpoint import CHECKPOINTS_DIR
from .train_data import Encoded, collate_fn, read_parts
from .train_dist import Dist, init_processes
from .train_eval import evaluate
from .train_freeze import apply_freeze, freeze_table
from .train_loss import summed_loss, supervised_tokens
from .train_optim import make_optimizer, make_schedule
from .train_params import TrainRecipe
from .train_parallel import enable_checkpointing, resolve_precision, sharded, unwrap, wrap

MODEL_DIR = "model"


@dataclass
class TrainResult:
    """Where a ``vlm`` run got to."""

    run_dir: Path
    steps_done: int
    total_steps: int
    losses: list[float]
    evaluation: dict[str, Any] | None
    interrupted: bool = False


@dataclass
class _Run:
    """What one training run holds while it steps."""

    recipe: TrainRecipe
    procs: Dist
    autocast: torch.dtype | None
    plan: Plan
    folder: TrainFolder
    model: nn.Module
    processor: Any
    encoder: Any
    table: list[dict[str, Any]]
    optimizer: torch.optim.Optimizer
    scheduler: Any
    log: TrainLog


def train(loaded: LoadedRecipe, resume: bool = False, overwrite: bool = False, show_progress: bool = True,
          argv: Sequence[str] = (), stop_after: int | None = None) -> TrainResult:
    """Train the recipe's model; ``stop_after`` N ends the run after step N with a checkpoint, as a
    preempted job would (``--resume`` goes on)."""
    recipe = loaded.recipe
    assert isinstance(recipe, TrainRecipe)
    procs = init_processes()
    autocast = resolve_precision(recipe, loaded, procs.device)
    if procs.world > 1 and recipe.distributed == "fsdp" and recipe.freeze.policy == "lora":
        raise UserError(f"{loaded.origin_of(('distributed',))}: distributed: fsdp with freeze.policy=lora is not "
                        "supported", hint="LoRA models fit one device each: use distributed=ddp")
    train_samples = read_parts(recipe, recipe.data.train_part)
    eval_samples = read_parts(recipe, recipe.data.eval_part)
    plan = make_plan(recipe, loaded, len(train_samples), procs.world)
    folder = TrainFolder(recipe.folder, outputs=(CHECKPOINTS_DIR, MODEL_DIR))
    error = None
    if procs.main:
        try:
            folder.start(loaded, argv, resume, overwrite, distributions=("peft", "step-framework"))
        except UserError as exc:
            error = exc
    procs.agree(error)
    seed_everything(recipe.seed)
    run = _build(recipe, procs, autocast, plan, folder)
    start = train_state.resume(folder.path, run.model, run.optimizer, run.scheduler, recipe, procs) if resume else 0
    procs.barrier()
    if procs.main:
        run.log.keep_until(start)
    if start >= plan.total_steps:
        procs.barrier()
        return TrainResult(folder.path, start, plan.total_steps, [line["loss"] for line in run.log.steps()], None)
    step, evaluation, interrupted = _steps(run, train_samples, eval_samples, start, stop_after, show_progress)
    return _finish(run, step, evaluation, interrupted)


def _build(recipe: TrainRecipe, procs: Dist, autocast: torch.dtype | None, plan: Plan, folder: TrainFolder) -> _Run:
    """Load, freeze and wrap the model; make its optimiser, schedule and log."""
    model, processor, model_type = load_model(recipe)
    encoder = encoder_for(model_type, recipe.encoder)
    model = apply_freeze(model, recipe.freeze.policy, recipe.lora)
    enable_checkpointing(model, recipe, procs)
    table = freeze_table(model)
    model = wrap(model, recipe, procs, autocast)
    model.train()
    optimizer = make_optimizer(model, recipe)
    scheduler = make_schedule(optimizer, recipe, plan.total_steps)
    return _Run(recipe, procs, autocast, plan, folder, model, processor, encoder, table, optimizer, scheduler,
                TrainLog(folder.path / LOG_FILE))


def _steps(run: _Run, train_samples: list[tuple[Path, Any]], eval_samples: list[tuple[Path, Any]], start: int,
           stop_after: int | None, show_progress: bool) -> tuple[int, dict[str, Any] | None, bool]:
    """Optimiser steps ``start+1 …`` to the last or to ``stop_after``; (last step, last evaluation, stopped early)."""
    recipe, procs, plan = run.recipe, run.procs, run.plan
    collate = collate_fn(run.encoder, run.processor.tokenizer.pad_token_id or 0)
    config = unwrap(run.model).config
    train_data = Encoded(train_samples, run.encoder, run.processor, config, recipe.data.max_tokens)
    eval_data = Encoded(eval_samples, run.encoder, run.processor, config, recipe.data.max_tokens)
    loader = torch.utils.data.DataLoader(train_data, batch_sampler=StepSampler(plan, procs.rank, start),
                                         collate_fn=collate, num_workers=recipe.data.num_workers)
    batches = iter(loader)
    progress = StepProgress(plan.total_steps, start, enabled=show_progress and procs.main)
    if procs.main:
        progress.note(_opening(run, len(train_samples)))
    evaluation: dict[str, Any] | None = None
    step = start
    for step in range(start + 1, plan.total_steps + 1):
        line = _optimiser_step(run, batches, step)
        if procs.main:
            run.log.append(line)
            progress.update(step, line["loss"], line["tokens_per_s"], line["lr"])
        last = step == plan.total_steps
        stopping = stop_after is not None and step >= stop_after and not last
        if (recipe.eval.every and step % recipe.eval.every == 0) or last:
            evaluation = evaluate(run.model, eval_samples, eval_data, collate, recipe, procs, run.autocast)
            if procs.main:
                run.log.append({"kind": "eval", "step": step, **evaluation})
                progress.note(f"eval at step {step}: loss {evaluation['loss']}, label accuracy "
                              f"{evaluation['accuracy']} ({evaluation['generated']} answers)")
        if (recipe.checkpoint_every and step % recipe.checkpoint_every == 0) or last or stopping:
            train_state.save_checkpoint(run.model, run.optimizer, run.scheduler, recipe, procs, run.folder.path, step)
            if procs.main:
                plot_curve(run.log.lines(), run.folder.path / CURVE_FILE, recipe.name)
        if stopping:
            progress.close()
            return step, evaluation, True
    progress.close()
    return step, evaluation, False


def _opening(run: _Run, samples: int) -> str:
    plan = run.plan
    return (f"step-train {run.recipe.name}: {samples} samples, {plan.total_steps} steps of {plan.global_batch} "
            f"({plan.accumulation} × {plan.batch_size} per process × {run.procs.world}), trainable "
            + ", ".join(f"{r['group']} {r['trained']:,}/{r['parameters']:,}" for r in run.table))


def _optimiser_step(run: _Run, batches: Iterator[dict[str, torch.Tensor]], step: int) -> dict[str, Any]:
    """One optimiser step over the plan's micro-batches; its ``train.jsonl`` line."""
    procs, plan = run.procs, run.plan
    began = time.perf_counter()
    micro = [next(batches) for _ in range(plan.accumulation)]
    global_tokens, = procs.all_sum([sum(supervised_tokens(b) for b in micro)])
    run.optimizer.zero_grad(set_to_none=True)
    summed = _backward(run, micro, global_tokens)
    if run.recipe.optimizer.max_grad_norm:
        torch.nn.utils.clip_grad_norm_([p for p in run.model.parameters() if p.requires_grad],
                                       run.recipe.optimizer.max_grad_norm)
    lr = run.optimizer.param_groups[0]["lr"]
    run.optimizer.step()
    run.scheduler.step()
    total_loss, tokens = procs.all_sum([summed, sum(int(b["attention_mask"].sum()) for b in micro)])
    seconds = time.perf_counter() - began
    return {"kind": "train", "step": step, "epoch": round(step / plan.steps_per_epoch, 4),
            "loss": total_loss / max(global_tokens, 1.0), "lr": lr, "tokens": int(tokens),
            "supervised_tokens": int(global_tokens), "samples": plan.global_batch,
            "seconds": round(seconds, 4), "tokens_per_s": round(tokens / seconds, 1)}


def _backward(run: _Run, micro: list[dict[str, torch.Tensor]], global_tokens: float) -> float:
    """Accumulate the micro-batches' gradients, synchronised once after the last; their summed loss."""
    model, procs = run.model, run.procs
    summed = 0.0
    for k, batch in enumerate(micro):
        sync = k == len(micro) - 1
        if sharded(run.recipe, procs):
            model.set_requires_gradient_sync(sync)  # reduce-scatter once, after the last micro-batch
        context = model.no_sync() if (isinstance(model, nn.parallel.DistributedDataParallel) and not sync) \
            else contextlib.nullcontext()
        with context:
            loss, _ = summed_loss(model, batch, run.autocast, procs.device)
            # DDP and FSDP average gradients over processes: multiply back to a global token mean
            (loss * procs.world / max(global_tokens, 1.0)).backward()
        summed += float(loss.detach())
    return summed


def _finish(run: _Run, step: int, evaluation: dict[str, Any] | None, interrupted: bool) -> TrainResult:
    """Save the model and ``metrics.json`` (unless stopped early)."""
    procs, plan = run.procs, run.plan
    losses = [line["loss"] for line in run.log.steps()] if procs.main else []
    if not interrupted and run.recipe.save_model:
        train_state.save_model(run.model, run.processor, run.folder.path / MODEL_DIR, run.recipe, procs)
    if not interrupted and procs.main:
        run.folder.write_metrics(_metrics(run, evaluation))
    procs.barrier()
    return TrainResult(run.folder.path, step, plan.total_steps, losses, evaluation, interrupted)


def _metrics(run: _Run, evaluation: dict[str, Any] | None) -> dict[str, Any]:
    steps = run.log.steps()
    return {"steps": run.plan.total_steps, "first_loss": steps[0]["loss"] if steps else None,
            "final_loss": steps[-1]["loss"] if steps else None, "eval": evaluation,
            "tokens_per_s": float(np.median([s["tokens_per_s"] for s in steps])) if steps else None,
            "samples_per_s": float(np.median([s["samples"] / s["seconds"] for s in steps])) if steps else None,
            "world_size": run.procs.world, "freeze": run.table}
