"""Train STEP-lite from STEP-CoT data: the recipe schema and the loop (``step-train`` runs it).

The loss is the decision's cross-entropy (the kind, then the marker when the label is one),
plus ``loss.cot`` times the chain-of-thought heads' losses (target known / in view, its
sector) and ``loss.stream_b`` times Stream B's direction loss. Setting either weight to 0,
``model.use_map``/``model.use_markers`` to false, or ``data.labels: base`` gives the paper's
ablations. The run folder holds recipe.yaml, provenance.json, train.jsonl (a line per epoch),
loss.png, metrics.json and model.safetensors (the epoch with the best held-out accuracy).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from pydantic import BaseModel, ConfigDict, Field

from step_framework.errors import UserError
from step_framework.run_folder import provenance, write_atomic

from .dataset import LiteArrays, build, categories_of
from .features import CHOICES, MARKER
from .model import LiteConfig, StepLite
from .weights import save

log = logging.getLogger(__name__)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class LiteData(_Section):
    """Where the samples come from."""

    dataset: str = Field(description="a STEP-CoT dataset folder made by step-data on train layouts")
    train_part: Literal["train", "heldout"] = Field("train", description="the part that trains")
    eval_part: Literal["train", "heldout"] = Field("heldout", description="the part that picks the best epoch")
    labels: Literal["all", "base"] = Field("all", description="base: markers replaced by the expert's base action "
                                                             "(the no-marker ablation)")


class LiteModelParams(_Section):
    """The network's size and input switches (see :class:`~step_plugins.lite.model.LiteConfig`)."""

    width: int = Field(32, ge=8, le=256, description="channels of the view and map encoders")
    hidden: int = Field(128, ge=16, le=2048, description="width of the trunk and heads")
    use_map: bool = Field(True, description="read the Annotated Semantic Map (false: the no-map ablation)")
    use_markers: bool = Field(True, description="choose markers (false: base actions only)")


class LiteLoss(_Section):
    cot: float = Field(0.5, ge=0.0, description="weight of the chain-of-thought heads (0: the no-CoT ablation)")
    stream_b: float = Field(0.5, ge=0.0, description="weight of Stream B's direction loss (0: the no-Stream-B ablation)")


class LiteTrainRecipe(_Section):
    """A ``step-train`` recipe with ``trainer: step_lite``."""

    trainer: Literal["step_lite"]
    name: str = Field(description="experiment name (default run folder runs/train/<name>)")
    seed: int = Field(0, description="seeds initialisation and the data order")
    description: str = Field("", description="free text")
    plugins: list[str] = Field(default_factory=list, description="extra modules imported first")
    data: LiteData
    model: LiteModelParams = Field(default_factory=LiteModelParams)
    loss: LiteLoss = Field(default_factory=LiteLoss)
    lr: float = Field(2e-3, gt=0, description="peak learning rate (AdamW, cosine decay)")
    weight_decay: float = Field(1e-4, ge=0)
    batch_size: int = Field(64, ge=1)
    epochs: int = Field(8, ge=1)
    device: Literal["auto", "cpu", "cuda"] = Field("auto", description="auto: cuda when available")
    threads: int | None = Field(None, ge=1, description="CPU threads for torch (default: torch's choice)")
    out_dir: str | None = Field(None, description="run folder (default runs/train/<name>)")
    export: str | None = Field(None, description="also copy the best weights here (how the shipped file is made)")


@dataclass
class LiteOutcome:
    run_dir: Path
    weights: Path
    sha256: str
    metrics: dict[str, Any]
    losses: list[float]


def _tensors(arrays: LiteArrays, rows: np.ndarray, device: torch.device) -> dict[str, torch.Tensor]:
    batch = {k: torch.from_numpy(v[rows]).to(device) for k, v in arrays.inputs.items()}
    batch["heat"] = batch["heat"].float()
    return batch


def _decision_loss(out: dict[str, torch.Tensor], kind: torch.Tensor, marker: torch.Tensor) -> torch.Tensor:
    loss = F.cross_entropy(out["kind"], kind)
    chose = kind == MARKER
    if chose.any():
        loss = loss + F.cross_entropy(out["markers"][chose], marker[chose])
    return loss


def _cot_loss(out: dict[str, torch.Tensor], known: torch.Tensor, sector: torch.Tensor) -> torch.Tensor:
    loss = F.binary_cross_entropy_with_logits(out["known"], known.float())
    have = sector >= 0
    if have.any():
        loss = loss + F.cross_entropy(out["sector"][have], sector[have])
    return loss


@torch.no_grad()
def correct_rows(model: StepLite, arrays: LiteArrays, device: torch.device, batch_size: int = 256) -> tuple[np.ndarray, float]:
    """Per row: is the argmax decision the label (the choice and, for markers, the marker)?
    Also the mean decision loss."""
    model.eval()
    right = np.zeros(len(arrays), dtype=bool)
    loss_sum = 0.0
    for start in range(0, len(arrays), batch_size):
        rows = np.arange(start, min(start + batch_size, len(arrays)))
        batch = _tensors(arrays, rows, device)
        kind, marker = torch.from_numpy(arrays.kind[rows]).to(device), torch.from_numpy(arrays.marker[rows]).to(device)
        out = model(batch)
        loss_sum += float(_decision_loss(out, kind, marker)) * len(rows)
        choice = out["kind"].argmax(dim=1)
        chosen = out["markers"].masked_fill(torch.isinf(out["markers"]), -1e9).argmax(dim=1)
        right[rows] = ((choice == kind) & ((kind != MARKER) | (chosen == marker))).cpu().numpy()
    return right, loss_sum / max(1, len(arrays))


def evaluate(model: StepLite, arrays: LiteArrays, device: torch.device) -> dict[str, Any]:
    """Held-out decision accuracy (choice and, for markers, the marker), overall and per label kind."""
    right, loss = correct_rows(model, arrays, device)
    per_kind = {CHOICES[k]: round(float(right[arrays.kind == k].mean()), 4) for k in np.unique(arrays.kind)}
    return {"loss": loss, "accuracy": float(right.mean()), "n": int(len(arrays)), "per_choice": per_kind}


def _device(name: str) -> torch.device:
    if name == "cuda" or (name == "auto" and torch.cuda.is_available()):
        if not torch.cuda.is_available():
            raise UserError("device: cuda asked but torch sees no GPU", hint="device: cpu or auto")
        return torch.device("cuda")
    return torch.device("cpu")


def train_lite(recipe: LiteTrainRecipe, recipe_yaml: str, argv: list[str], show_progress: bool = True,
               overwrite: bool = False) -> LiteOutcome:
    """Train, evaluate every epoch, keep the best epoch's weights; returns where they are."""
    run_dir = Path(recipe.out_dir or f"runs/train/{recipe.name}")
    if (run_dir / "metrics.json").exists() and not overwrite:
        raise UserError(f"{run_dir} already holds a finished STEP-lite run", hint="--overwrite, or another out_dir")
    run_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(run_dir / "recipe.yaml", recipe_yaml)
    import json

    write_atomic(run_dir / "provenance.json", json.dumps(provenance(["step-framework"], argv), indent=2) + "\n")
    if recipe.threads:
        torch.set_num_threads(recipe.threads)
    device = _device(recipe.device)
    torch.manual_seed(recipe.seed)
    rng = np.random.default_rng(recipe.seed)
    dataset = Path(recipe.data.dataset)
    started = time.perf_counter()
    categories = categories_of(dataset)
    train = build(dataset, recipe.data.train_part, categories, recipe.data.labels)
    held = build(dataset, recipe.data.eval_part, categories, recipe.data.labels)
    encode_s = time.perf_counter() - started
    config = LiteConfig(categories=categories, **recipe.model.model_dump())
    model = StepLite(config).to(device)
    optimiser = torch.optim.AdamW(model.parameters(), lr=recipe.lr, weight_decay=recipe.weight_decay)
    steps_per_epoch = math.ceil(len(train) / recipe.batch_size)
    total = steps_per_epoch * recipe.epochs
    schedule = torch.optim.lr_scheduler.LambdaLR(optimiser, lambda s: 0.5 * (1 + math.cos(math.pi * min(s, total) / total)))
    from step_plugins.learning.train_logs import TrainLog, plot_curve

    train_log = TrainLog(run_dir / "train.jsonl")
    write_atomic(train_log.path, "")
    weights = run_dir / "model.safetensors"
    best, losses, step = -1.0, [], 0
    has_direction = len(train.direction_row) > 0 and recipe.loss.stream_b > 0 and config.use_map
    train_started = time.perf_counter()
    for epoch in range(1, recipe.epochs + 1):
        model.train()
        order = rng.permutation(len(train))
        d_order = rng.permutation(len(train.direction_row)) if has_direction else None
        epoch_loss, seen = 0.0, 0
        for b in range(steps_per_epoch):
            rows = order[b * recipe.batch_size:(b + 1) * recipe.batch_size]
            batch = _tensors(train, rows, device)
            kind = torch.from_numpy(train.kind[rows]).to(device)
            out = model(batch)
            loss = _decision_loss(out, kind, torch.from_numpy(train.marker[rows]).to(device))
            if recipe.loss.cot > 0:
                loss = loss + recipe.loss.cot * _cot_loss(out, torch.from_numpy(train.known[rows]).to(device),
                                                          torch.from_numpy(train.sector[rows]).to(device))
            if has_direction:
                half = max(1, len(rows) // 2)  # direction questions: half a batch per step
                picks = d_order[(np.arange(half) + b * half) % len(d_order)]
                d_batch = _tensors(train, train.direction_row[picks], device)
                d_batch["heat"] = torch.stack([torch.from_numpy(train.direction_heat[picks]).float().to(device),
                                               torch.zeros_like(d_batch["heat"][:, 1])], dim=1)
                sector = torch.from_numpy(train.direction_sector[picks]).to(device)
                loss = loss + recipe.loss.stream_b * F.cross_entropy(model.direction_logits(d_batch), sector)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
            optimiser.step()
            schedule.step()
            step += 1
            epoch_loss += loss.item() * len(rows)
            seen += len(rows)
        losses.append(epoch_loss / seen)
        result = evaluate(model, held, device)
        train_log.append({"kind": "train", "step": step, "epoch": epoch, "loss": round(losses[-1], 5),
                          "elapsed_s": round(time.perf_counter() - train_started, 1)})
        train_log.append({"kind": "eval", "step": step, "epoch": epoch, "loss": round(result["loss"], 5),
                          "accuracy": round(result["accuracy"], 4)})
        if show_progress:
            log.info("epoch %d/%d: train loss %.4f, held-out loss %.4f, accuracy %.3f (%.0f s)", epoch, recipe.epochs,
                     losses[-1], result["loss"], result["accuracy"], time.perf_counter() - train_started)
        if result["accuracy"] > best:
            best = result["accuracy"]
            best_epoch, best_result = epoch, result
            digest = save(model, weights, extra={"recipe": recipe.name, "epoch": epoch, "seed": recipe.seed,
                                                 "dataset": str(dataset), "heldout_accuracy": round(best, 4)})
    plot_curve(train_log.lines(), run_dir / "loss.png", f"STEP-lite {recipe.name}")
    metrics = {"best_epoch": best_epoch, "heldout": best_result, "train_samples": len(train),
               "heldout_samples": len(held), "direction_samples": int(len(train.direction_row)),
               "dropped": {"train": train.dropped, "heldout": held.dropped},
               "parameters": sum(p.numel() for p in model.parameters()), "encode_s": round(encode_s, 1),
               "train_s": round(time.perf_counter() - train_started, 1), "device": str(device),
               "threads": torch.get_num_threads(), "sha256": digest, "losses": [round(x, 5) for x in losses]}
    write_atomic(run_dir / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    if recipe.export:
        export = Path(recipe.export)
        export.parent.mkdir(parents=True, exist_ok=True)
        export.write_bytes(weights.read_bytes())
    return LiteOutcome(run_dir, weights, digest, metrics, losses)
