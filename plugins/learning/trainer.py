"""``step-train``'s training loop: one process, or one per device under ``torchrun``.

Per optimiser step ``s`` the global batch is samples ``s·G … s·G+G-1`` of the epoch's
permutation (seeded by ``seed`` and the epoch; a partial last batch is dropped, and the next
epoch reshuffles). Rank ``r`` of ``W`` takes the ``r``-th contiguous ``G/W`` of them and runs
them as ``G/(batch_size·W)`` micro-batches. The loss is the mean cross-entropy over every
supervised token of the global batch: each micro-batch's summed loss is divided by the global
token count (summed over ranks before the step), so one process and ``W`` processes compute
the same loss and gradient, up to float summation order.

Device rules: ``precision: auto`` is bf16 autocast (fp32 master weights) on CUDA and fp32 on
CPU; ``bf16`` on CPU is refused (a UserError). ``gradient_checkpointing`` applies on CUDA and is
ignored on CPU with a log line. Under ``torchrun`` the backend is nccl on CUDA and gloo on CPU;
``distributed: ddp`` wraps the model in DistributedDataParallel (``find_unused_parameters`` on,
since a text-only batch leaves the projector without gradient), ``distributed: fsdp`` shards it
with ``torch.distributed.fsdp.fully_shard`` per decoder layer (checkpoints gather full state
dicts on rank 0; label accuracy needs generation on one rank and is skipped under FSDP).
Rank 0 writes the run folder; every rank saves its own RNG state.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import inspect
import logging
import math
import os
import random
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

from step_framework.errors import UserError
from step_framework.importing import import_attribute
from step_framework.plugins import import_plugin
from step_framework.recipe import LoadedRecipe
from step_framework.run_folder import RunFolder, provenance, write_atomic

from .encode import IMAGE_KEYS
from . import train_checkpoint as ckpt
from .train_freeze import apply_freeze, freeze_table
from .train_logs import CURVE_FILE, LOG_FILE, StepProgress, TrainLog, plot_curve
from .train_params import TrainRecipe

log = logging.getLogger(__name__)

#: model_type of a checkpoint -> (model class "module:attr", encoder module with encode_sample and collate).
BACKBONES: dict[str, tuple[str, str]] = {
    "qwen2_5_vl": ("transformers:Qwen2_5_VLForConditionalGeneration", "step_plugins.learning.encode"),
    "step_qwen2_5_vl": ("step_plugins.step_model.model:StepQwenVLForConditionalGeneration", "step_plugins.learning.encode"),
}
MODEL_DIR = "model"
METRICS_FILE = "metrics.json"
IGNORE = -100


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


# --------------------------------------------------------------------------- processes


@dataclass(frozen=True)
class Dist:
    """This process's place among the training processes."""

    rank: int = 0
    world: int = 1
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))

    @property
    def main(self) -> bool:
        return self.rank == 0

    def all_sum(self, values: Sequence[float]) -> list[float]:
        tensor = torch.tensor(list(values), dtype=torch.float64, device=self.device)
        if self.world > 1:
            dist.all_reduce(tensor)
        return tensor.tolist()

    def barrier(self) -> None:
        if self.world > 1:
            dist.barrier()

    def agree(self, error: UserError | None) -> None:
        """Raise rank 0's error on every rank (so no rank waits for one that gave up)."""
        if self.world == 1:
            if error is not None:
                raise error
            return
        box = [(error.message, error.hint) if error is not None else None]
        dist.broadcast_object_list(box, src=0)
        if box[0] is not None:
            raise UserError(*box[0])


def init_processes() -> Dist:
    """One process, or the torchrun process group (nccl on CUDA, gloo on CPU)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    cuda = torch.cuda.is_available()
    local = int(os.environ.get("LOCAL_RANK", "0"))
    device = torch.device(f"cuda:{local}") if cuda else torch.device("cpu")
    if cuda:
        torch.cuda.set_device(device)
    if world == 1:
        return Dist(device=device)
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if cuda else "gloo")
    return Dist(rank=dist.get_rank(), world=dist.get_world_size(), device=device)


# --------------------------------------------------------------------------- data


def read_parts(recipe: TrainRecipe, part: str) -> list[tuple[Path, Any]]:
    """(dataset folder, sample) of ``part`` over the recipe's datasets and streams, in order."""
    from step_plugins.data.records import DATA_DIR, read_samples, shard_paths

    found = []
    for name in recipe.data.datasets:
        folder = Path(name)
        if not (folder / DATA_DIR).is_dir() or not shard_paths(folder, part) and not shard_paths(folder):
            raise UserError(f"data.datasets: {folder} is not a dataset folder (no {DATA_DIR}/*.jsonl shards)",
                            hint="name folders made by `step-data RECIPE.yaml`")
        found += [(folder, s) for s in read_samples(folder, part) if s.stream in recipe.data.streams]
    return found


class Encoded(torch.utils.data.Dataset):
    """Samples encoded on demand (in DataLoader workers when ``data.num_workers`` > 0)."""

    def __init__(self, samples: list[tuple[Path, Any]], encoder: ModuleType, processor: Any, model_config: Any,
                 max_tokens: int | None) -> None:
        self.samples, self.encoder, self.processor, self.model_config = samples, encoder, processor, model_config
        self.max_tokens = max_tokens

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        folder, sample = self.samples[index]
        encoded = self.encoder.encode_sample(sample, folder, self.processor, self.model_config)
        length = encoded["input_ids"].shape[-1]
        # token rows (input ids, masks, labels, token types) as 1-D rows; image tensors as they are
        encoded = {k: (v.reshape(-1) if k not in IMAGE_KEYS and v.shape[-1] == length else v) for k, v in encoded.items()}
        if self.max_tokens and encoded["input_ids"].shape[0] > self.max_tokens:
            supervised = (encoded["labels"] != IGNORE).nonzero()
            if supervised.numel() == 0 or int(supervised[0]) >= self.max_tokens:
                raise UserError(f"sample {sample.id}: its prompt alone exceeds data.max_tokens={self.max_tokens}",
                                hint="raise data.max_tokens (images cannot be cut)")
            encoded = {k: (v[: self.max_tokens] if k not in IMAGE_KEYS else v) for k, v in encoded.items()}
        return encoded


def collate_fn(encoder: ModuleType, pad_token_id: int) -> Any:
    collate = encoder.collate
    if "pad_token_id" in inspect.signature(collate).parameters:
        return lambda items: collate(items, pad_token_id=pad_token_id)
    return collate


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


# --------------------------------------------------------------------------- model


def resolve_precision(recipe: TrainRecipe, loaded: LoadedRecipe, device: torch.device) -> torch.dtype | None:
    """The autocast dtype (None: fp32)."""
    cuda = device.type == "cuda"
    if recipe.precision == "bf16" and not cuda:
        raise UserError(f"{loaded.origin_of(('precision',))}: precision: bf16 needs a CUDA device, and torch sees "
                        "none", hint="use precision=fp32 (or auto) on CPU")
    if recipe.precision == "auto":
        return torch.bfloat16 if cuda else None
    return torch.bfloat16 if recipe.precision == "bf16" else None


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
    cls = import_attribute(BACKBONES[model_type][0])
    try:
        model = cls.from_pretrained(recipe.model, dtype=torch.float32, local_files_only=recipe.local_files_only)
        processor = ImageOnlyQwenVLProcessor.from_pretrained(recipe.model, local_files_only=recipe.local_files_only)
    except (OSError, ValueError) as exc:
        raise UserError(f"model: cannot load '{recipe.model}': {exc}") from exc
    if processor.chat_template is None and getattr(processor.tokenizer, "chat_template", None):
        processor.chat_template = processor.tokenizer.chat_template
    model.config.use_cache = False
    return model, processor, model_type


def _unwrap(model: nn.Module) -> nn.Module:
    return model.module if isinstance(model, nn.parallel.DistributedDataParallel) else model


def wrap(model: nn.Module, recipe: TrainRecipe, procs: Dist, autocast: torch.dtype | None) -> nn.Module:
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


def make_optimizer(model: nn.Module, recipe: TrainRecipe) -> torch.optim.Optimizer:
    o = recipe.optimizer
    trained = [(n, p) for n, p in model.named_parameters() if p.requires_grad]
    decay = [p for n, p in trained if p.ndim >= 2 and "boundary" not in n]
    rest = [p for n, p in trained if not (p.ndim >= 2 and "boundary" not in n)]
    groups = [{"params": decay, "weight_decay": o.weight_decay}, {"params": rest, "weight_decay": 0.0}]
    return torch.optim.AdamW([g for g in groups if g["params"]], lr=o.lr, betas=o.betas, eps=o.eps)


def lr_lambda(recipe: TrainRecipe, total: int) -> Any:
    s = recipe.schedule
    warmup = s.warmup_steps if s.warmup_steps is not None else int(math.ceil(s.warmup_ratio * total))

    def factor(step: int) -> float:  # ``step`` optimiser steps done; the lr of the next one
        if warmup and step < warmup:
            return (step + 1) / (warmup + 1)
        span = max(1, total - warmup)
        progress = min(1.0, (step - warmup) / span)
        return s.min_lr_ratio + (1 - s.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * progress))

    return factor


def summed_loss(model: nn.Module, batch: dict[str, torch.Tensor], autocast: torch.dtype | None,
                device: torch.device) -> tuple[torch.Tensor, int]:
    """(summed next-token cross-entropy over supervised tokens, their count) of one batch."""
    labels = batch["labels"].to(device)
    inputs = {k: v.to(device) for k, v in batch.items() if k != "labels"}
    with torch.autocast(device.type, dtype=autocast, enabled=autocast is not None):
        logits = model(**inputs, use_cache=False).logits
    target = labels[:, 1:]
    loss = nn.functional.cross_entropy(logits[:, :-1].float().flatten(0, 1), target.flatten(),
                                       ignore_index=IGNORE, reduction="sum")
    return loss, int((target != IGNORE).sum())


def trainable_state(model: nn.Module, recipe: TrainRecipe) -> dict[str, torch.Tensor]:
    if recipe.distributed == "fsdp" and dist.is_initialized():
        from torch.distributed.checkpoint.state_dict import StateDictOptions, get_model_state_dict

        full = get_model_state_dict(model, options=StateDictOptions(full_state_dict=True, cpu_offload=True))
        names = {n for n, p in model.named_parameters() if p.requires_grad}
        return {k: v for k, v in full.items() if k in names}
    return {n: p.detach().cpu().clone() for n, p in _unwrap(model).named_parameters() if p.requires_grad}


def optimizer_state(model: nn.Module, optimizer: torch.optim.Optimizer, recipe: TrainRecipe) -> dict[str, Any]:
    if recipe.distributed == "fsdp" and dist.is_initialized():
        from torch.distributed.checkpoint.state_dict import StateDictOptions, get_optimizer_state_dict

        return get_optimizer_state_dict(model, optimizer,
                                        options=StateDictOptions(full_state_dict=True, cpu_offload=True))
    return optimizer.state_dict()


def restore(model: nn.Module, optimizer: torch.optim.Optimizer, recipe: TrainRecipe, saved: dict[str, Any]) -> None:
    if recipe.distributed == "fsdp" and dist.is_initialized():
        from torch.distributed.checkpoint.state_dict import (StateDictOptions, set_model_state_dict,
                                                             set_optimizer_state_dict)

        options = StateDictOptions(full_state_dict=True, strict=False)
        set_model_state_dict(model, saved["trainable"], options=options)
        set_optimizer_state_dict(model, optimizer, saved["optimizer"], options=options)
        return
    params = dict(_unwrap(model).named_parameters())
    missing = [n for n in saved["trainable"] if n not in params]
    if missing:
        raise UserError(f"the checkpoint holds parameters this model lacks: {missing[:3]}",
                        hint="resume with the recipe the run was started with")
    with torch.no_grad():
        for name, value in saved["trainable"].items():
            params[name].copy_(value)
    optimizer.load_state_dict(saved["optimizer"])


# --------------------------------------------------------------------------- evaluation


def evaluate(model: nn.Module, samples: list[tuple[Path, Any]], data: Encoded, collate: Any, recipe: TrainRecipe,
             procs: Dist, autocast: torch.dtype | None) -> dict[str, Any]:
    """Held-out loss over the first ``eval.samples`` and label accuracy over the first ``eval.generate``
    Stream A samples, each process taking every W-th one."""
    from step_framework.types import Decision
    from step_plugins.data.samples import same_decision
    from step_plugins.vlm.parser import parse_decision

    e = recipe.eval
    net = _unwrap(model)
    was_training = net.training
    net.eval()
    loss = count = 0.0
    n_loss = min(e.samples, len(samples))
    # every rank runs the same number of forward passes (FSDP needs it); padding ones weigh 0
    per_rank = math.ceil(n_loss / procs.world)
    with torch.no_grad():
        for k in range(0, per_rank, recipe.batch_size):
            picks = [(k + j) * procs.world + procs.rank for j in range(min(recipe.batch_size, per_rank - k))]
            real = [i for i in picks if i < n_loss]
            batch = collate([data[i if i < n_loss else 0] for i in picks])
            if len(real) < len(picks):
                batch["labels"][len(real):] = IGNORE
            summed, tokens = summed_loss(model if recipe.distributed == "fsdp" else net, batch, autocast,
                                         procs.device)
            loss += float(summed)
            count += tokens
    right = asked = 0.0
    tried = recipe.distributed != "fsdp" or procs.world == 1
    if tried and e.generate:
        stream_a = [i for i, (_, s) in enumerate(samples) if s.label is not None][: e.generate]
        categories = sorted({s.label["target"] for _, s in samples if s.label and s.label.get("target")})
        tokenizer = data.processor.tokenizer
        with torch.no_grad():
            for i in stream_a[procs.rank::procs.world]:
                encoded = data[i]
                cut = int((encoded["labels"] != IGNORE).nonzero()[0])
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
    loss, count, right, asked = procs.all_sum([loss, count, right, asked])
    if was_training:
        net.train()
    return {"loss": loss / count if count else None, "eval_tokens": int(count),
            "accuracy": right / asked if asked else None, "generated": int(asked)}


# --------------------------------------------------------------------------- the run


class TrainFolder(RunFolder):
    """A training run's folder: ``train.jsonl`` plays the part of ``results.jsonl``."""

    @property
    def results_path(self) -> Path:
        return self.path / LOG_FILE

    def clear(self) -> None:
        import shutil

        for name in (LOG_FILE, CURVE_FILE, METRICS_FILE):
            (self.path / name).unlink(missing_ok=True)
        for name in (ckpt.CHECKPOINTS_DIR, MODEL_DIR):
            shutil.rmtree(self.path / name, ignore_errors=True)


@dataclass
class TrainOutcome:
    run_dir: Path
    steps_done: int
    total_steps: int
    losses: list[float]
    evaluation: dict[str, Any] | None
    interrupted: bool = False


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def train(loaded: LoadedRecipe, resume: bool = False, overwrite: bool = False, show_progress: bool = True,
          argv: Sequence[str] = (), stop_after: int | None = None) -> TrainOutcome:
    """Train the recipe's model; ``stop_after`` N ends the run after step N with a checkpoint, as a
    preempted job would (``--resume`` goes on)."""
    recipe = loaded.recipe
    assert isinstance(recipe, TrainRecipe)
    procs = init_processes()
    autocast = resolve_precision(recipe, loaded, procs.device)
    if procs.world > 1 and recipe.distributed == "fsdp" and recipe.freeze.policy == "lora":
        raise UserError(f"{loaded.origin_of(('distributed',))}: distributed: fsdp with freeze.policy=lora is not "
                        "supported", hint="LoRA models fit one device each: use distributed=ddp")
    for entry in loaded.plugin_modules:
        import_plugin(entry, "named by the training recipe")
    train_samples = read_parts(recipe, recipe.data.train_part)
    eval_samples = read_parts(recipe, recipe.data.eval_part)
    plan = make_plan(recipe, loaded, len(train_samples), procs.world)
    folder = TrainFolder(recipe.folder)
    error = None
    if procs.main:
        try:
            if overwrite and folder.has_results():
                folder.clear()
            folder.prepare(loaded.to_dict(), provenance(["peft", "step-framework"], list(argv)), resume, overwrite)
        except UserError as exc:  # the run folder's words name step-run's key
            error = UserError(exc.message.replace("run.out_dir", "out_dir"), exc.hint.replace("run.out_dir", "out_dir"))
    procs.agree(error)
    seed_everything(recipe.seed)
    model, processor, model_type = load_model(recipe)
    encoder = encoder_for(model_type, recipe.encoder)
    model = apply_freeze(model, recipe.freeze.policy, recipe.lora)
    if recipe.gradient_checkpointing:
        if procs.device.type == "cuda":
            _unwrap(model).gradient_checkpointing_enable(gradient_checkpointing_kwargs={"use_reentrant": False})
        elif procs.main:
            log.warning("gradient_checkpointing is ignored on CPU (it saves GPU memory, at a compute cost)")
    table = freeze_table(model)
    model = wrap(model, recipe, procs, autocast)
    model.train()
    optimizer = make_optimizer(model, recipe)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lr_lambda(recipe, plan.total_steps))
    trainlog = TrainLog(folder.path / LOG_FILE)

    start = 0
    latest = ckpt.latest(folder.path) if resume else None
    if latest is not None:
        saved = ckpt.load(latest, procs.rank)
        restore(model, optimizer, recipe, saved)
        scheduler.load_state_dict(saved["scheduler"])
        if saved["rng"] is not None:
            ckpt.set_rng_state(saved["rng"])
        start = int(saved["state"]["step"])
    procs.barrier()
    if procs.main:
        trainlog.keep_until(start)
    if start >= plan.total_steps:
        procs.barrier()
        losses = [line["loss"] for line in trainlog.steps()]
        return TrainOutcome(folder.path, start, plan.total_steps, losses, None)

    pad = processor.tokenizer.pad_token_id or 0
    collate = collate_fn(encoder, pad)
    train_data = Encoded(train_samples, encoder, processor, _unwrap(model).config, recipe.data.max_tokens)
    eval_data = Encoded(eval_samples, encoder, processor, _unwrap(model).config, recipe.data.max_tokens)
    loader = torch.utils.data.DataLoader(train_data, batch_sampler=StepSampler(plan, procs.rank, start),
                                         collate_fn=collate, num_workers=recipe.data.num_workers)
    batches = iter(loader)
    progress = StepProgress(plan.total_steps, start, enabled=show_progress and procs.main)
    if procs.main:
        progress.note(f"step-train {recipe.name}: {len(train_samples)} samples, {plan.total_steps} steps of "
                      f"{plan.global_batch} ({plan.accumulation} × {plan.batch_size} per process × {procs.world}), "
                      f"trainable " + ", ".join(f"{r['group']} {r['trained']:,}/{r['parameters']:,}" for r in table))
    evaluation: dict[str, Any] | None = None
    interrupted = False
    step = start
    for step in range(start + 1, plan.total_steps + 1):
        began = time.perf_counter()
        micro = [next(batches) for _ in range(plan.accumulation)]
        counts = [int((b["labels"][:, 1:] != IGNORE).sum()) for b in micro]
        global_tokens, = procs.all_sum([sum(counts)])
        optimizer.zero_grad(set_to_none=True)
        summed = 0.0
        for k, batch in enumerate(micro):
            sync = k == len(micro) - 1
            if recipe.distributed == "fsdp" and procs.world > 1:
                model.set_requires_gradient_sync(sync)  # reduce-scatter once, after the last micro-batch
            context = model.no_sync() if (isinstance(model, nn.parallel.DistributedDataParallel) and not sync) \
                else contextlib.nullcontext()
            with context:
                loss, _ = summed_loss(model, batch, autocast, procs.device)
                # DDP and FSDP average gradients over processes: multiply back to a global token mean
                (loss * procs.world / max(global_tokens, 1.0)).backward()
            summed += float(loss.detach())
        if recipe.optimizer.max_grad_norm:
            torch.nn.utils.clip_grad_norm_([p for p in model.parameters() if p.requires_grad],
                                           recipe.optimizer.max_grad_norm)
        lr = optimizer.param_groups[0]["lr"]
        optimizer.step()
        scheduler.step()
        total_loss, tokens = procs.all_sum([summed, sum(int(b["attention_mask"].sum()) for b in micro)])
        seconds = time.perf_counter() - began
        line = {"kind": "train", "step": step, "epoch": round(step / plan.steps_per_epoch, 4),
                "loss": total_loss / max(global_tokens, 1.0), "lr": lr, "tokens": int(tokens),
                "supervised_tokens": int(global_tokens), "samples": plan.global_batch,
                "seconds": round(seconds, 4), "tokens_per_s": round(tokens / seconds, 1)}
        if procs.main:
            trainlog.append(line)
            progress.update(step, line["loss"], line["tokens_per_s"], lr)
        last = step == plan.total_steps
        stopping = stop_after is not None and step >= stop_after and not last
        if (recipe.eval.every and step % recipe.eval.every == 0) or last:
            evaluation = evaluate(model, eval_samples, eval_data, collate, recipe, procs, autocast)
            if procs.main:
                trainlog.append({"kind": "eval", "step": step, **evaluation})
                progress.note(f"eval at step {step}: loss {evaluation['loss']}, label accuracy "
                              f"{evaluation['accuracy']} ({evaluation['generated']} answers)")
        if (recipe.checkpoint_every and step % recipe.checkpoint_every == 0) or last or stopping:
            save_checkpoint(model, optimizer, scheduler, recipe, procs, folder.path, step)
            if procs.main:
                plot_curve(trainlog.lines(), folder.path / CURVE_FILE, recipe.name)
        if stopping:
            interrupted = True
            break
    progress.close()
    losses = [line["loss"] for line in trainlog.steps()] if procs.main else []
    if not interrupted and recipe.save_model:
        save_model(model, processor, folder.path / MODEL_DIR, recipe, procs)
    if not interrupted and procs.main:
        steps = trainlog.steps()
        metrics = {"steps": plan.total_steps, "first_loss": steps[0]["loss"] if steps else None,
                   "final_loss": steps[-1]["loss"] if steps else None, "eval": evaluation,
                   "tokens_per_s": float(np.median([s["tokens_per_s"] for s in steps])) if steps else None,
                   "samples_per_s": float(np.median([s["samples"] / s["seconds"] for s in steps])) if steps else None,
                   "world_size": procs.world, "freeze": table}
        write_atomic(folder.path / METRICS_FILE, json.dumps(metrics, indent=2) + "\n")
    procs.barrier()
    return TrainOutcome(folder.path, step, plan.total_steps, losses, evaluation, interrupted)


def save_checkpoint(model: nn.Module, optimizer: torch.optim.Optimizer, scheduler: Any, recipe: TrainRecipe,
                    procs: Dist, run_dir: Path, step: int) -> None:
    trainable = trainable_state(model, recipe)
    optim = optimizer_state(model, optimizer, recipe)
    tmp = ckpt.staging(run_dir, step)
    if procs.main:
        import shutil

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
    if recipe.distributed == "fsdp" and dist.is_initialized():
        from torch.distributed.checkpoint.state_dict import StateDictOptions, get_model_state_dict

        full = get_model_state_dict(model, options=StateDictOptions(full_state_dict=True, cpu_offload=True))
        if procs.main:
            base = import_attribute(BACKBONES[model.config.model_type][0]).from_pretrained(
                recipe.model, dtype=torch.float32, local_files_only=recipe.local_files_only)
            base.load_state_dict(full)
            base.config.use_cache = True
            base.save_pretrained(out)
            processor.save_pretrained(out)
        return
    if not procs.main:
        return
    net = _unwrap(model)
    if recipe.freeze.policy == "lora":
        net = net.merge_and_unload()
    net.config.use_cache = True
    net.save_pretrained(out)
    processor.save_pretrained(out)
