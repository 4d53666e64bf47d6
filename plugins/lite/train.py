"""Train STEP-lite from STEP-CoT data: ``step-train``'s ``step_lite`` trainer (its recipe schema is
:class:`~step_plugins.lite.train_params.LiteTrainRecipe`).

The loss is the decision's cross-entropy (the kind, weighted per class with
``loss.container_choices``; the marker when the label is one; with ``model.containers`` the
container's category when the label opens or closes one), plus ``loss.cot`` times the
chain-of-thought heads' losses (target known / in view, its sector), ``loss.stream_b`` times Stream B's direction loss and, with ``model.where``,
``loss.where`` times the where-to-look head's cross-entropy against the true instance cells.
With ``model.cot_condition`` the decision reads the true facts in training (``cot_forcing`` of
the rows) and its own predictions at evaluation, as at inference. Setting either weight to 0,
``model.use_map``/``model.use_markers`` to false, or ``data.labels: base`` gives the paper's
ablations. The run folder holds recipe.yaml, provenance.json, train.jsonl (a line per epoch),
loss.png, metrics.json and model.safetensors (the epoch with the best held-out accuracy).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from step_framework.errors import UserError
from step_framework.folder_lock import check_not_written
from step_framework.param_groups import weight_decay_groups
from step_framework.recipe import LoadedRecipe
from step_framework.run_folder import METRICS_FILE, write_atomic
from step_framework.seeding import seed_everything
from step_framework.stages import BuildContext
from step_framework.train_log import CURVE_FILE, LOG_FILE, TrainFolder, TrainLog, plot_curve
from step_framework.training import TrainOutcome, TrainRequest

from .dataset import LATER_INPUTS, LiteArrays, build, categories_of, dataset_vocabulary
from .features import CHOICES, CONTAINER_ACTIONS, MARKER, NAVIGATE
from .model import LiteConfig, StepLite
from .provenance import fingerprints, run_provenance
from .search_rule import SearchPlaces
from .train_params import LiteTrainRecipe
from .weights import load, save, sha256
from .where import GRID, quality

log = logging.getLogger(__name__)

WEIGHTS_FILE = "model.safetensors"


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


def _opens_or_closes(kind: torch.Tensor) -> torch.Tensor:
    """The rows whose choice is a container's (``open`` / ``close``)."""
    return torch.isin(kind, torch.tensor(list(CONTAINER_ACTIONS), device=kind.device))


def _decision_loss(out: dict[str, torch.Tensor], kind: torch.Tensor, marker: torch.Tensor,
                   container: torch.Tensor | None = None, choice_weights: torch.Tensor | None = None) -> torch.Tensor:
    """The decision's cross-entropy; ``choice_weights`` weighs the kind head's classes (None: alike)."""
    loss = F.cross_entropy(out["kind"], kind, weight=choice_weights)
    chose = kind == MARKER
    if chose.any():
        loss = loss + F.cross_entropy(out["markers"][chose], marker[chose])
    if "container" in out and container is not None:
        opened = _opens_or_closes(kind)
        if opened.any():
            loss = loss + F.cross_entropy(out["container"][opened], container[opened])
    if "destination" in out and container is not None:
        walks = kind == NAVIGATE
        if walks.any():
            loss = loss + F.cross_entropy(out["destination"][walks], container[walks])
    return loss


def _labels(arrays: LiteArrays, rows: np.ndarray, device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The decision labels of ``rows``: choice, marker row, category (a container's or a destination's)."""
    return tuple(torch.from_numpy(a[rows]).to(device) for a in (arrays.kind, arrays.marker, arrays.container))


def _cot_loss(out: dict[str, torch.Tensor], known: torch.Tensor, sector: torch.Tensor) -> torch.Tensor:
    loss = F.binary_cross_entropy_with_logits(out["known"], known.float())
    have = sector >= 0
    if have.any():
        loss = loss + F.cross_entropy(out["sector"][have], sector[have])
    return loss


def _where_loss(out: dict[str, torch.Tensor], where: torch.Tensor, have: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of the where-to-look logits against the target distributions, over the
    channels that have a target."""
    if not have.any():
        return out["where"].sum() * 0.0
    ce = -(where.float() * F.log_softmax(out["where"], dim=-1)).sum(dim=-1)
    return ce[have].mean()


def true_facts(arrays: LiteArrays, rows: np.ndarray, device: torch.device, forced: np.ndarray | None = None) -> dict[str, torch.Tensor]:
    """The true chain-of-thought facts of ``rows`` as :meth:`StepLite.forward`'s ``facts``
    (forced on every row unless ``forced`` says otherwise)."""
    forced = np.ones(len(rows), dtype=bool) if forced is None else forced
    return {"known": torch.from_numpy(arrays.known[rows]).to(device), "sector": torch.from_numpy(arrays.sector[rows]).to(device),
            "where": torch.from_numpy(arrays.where[rows]).to(device), "where_have": torch.from_numpy(arrays.where_have[rows]).to(device),
            "forced": torch.from_numpy(forced).to(device)}


@torch.no_grad()
def correct_rows(model: StepLite, arrays: LiteArrays, device: torch.device, batch_size: int = 256,
                 forced: bool = False) -> tuple[np.ndarray, float]:
    """Per row: is the argmax decision the label (the choice and, for markers, the marker; for
    ``open`` / ``close``, the container's category; for ``navigate``, the destination's)?
    Also the mean decision loss. ``forced``: the decision reads the true facts (with
    ``cot_condition``; a diagnostic), else the model's own, as at inference."""
    model.eval()
    right = np.zeros(len(arrays), dtype=bool)
    loss_sum = 0.0
    for start in range(0, len(arrays), batch_size):
        rows = np.arange(start, min(start + batch_size, len(arrays)))
        batch = _tensors(arrays, rows, device)
        kind, marker, container = _labels(arrays, rows, device)
        out = model(batch, true_facts(arrays, rows, device) if forced else None)
        loss_sum += float(_decision_loss(out, kind, marker, container)) * len(rows)
        choice = out["kind"].argmax(dim=1)
        chosen = out["markers"].masked_fill(torch.isinf(out["markers"]), -1e9).argmax(dim=1)
        ok = (choice == kind) & ((kind != MARKER) | (chosen == marker))
        if "container" in out:  # the planner never names an unknown category (index 0)
            named = out["container"][:, 1:].argmax(dim=1) + 1
            ok &= ~_opens_or_closes(kind) | (named == container)
        if "destination" in out:
            named = out["destination"][:, 1:].argmax(dim=1) + 1
            ok &= (kind != NAVIGATE) | (named == container)
        right[rows] = ok.cpu().numpy()
    return right, loss_sum / max(1, len(arrays))


def evaluate(model: StepLite, arrays: LiteArrays, device: torch.device) -> dict[str, Any]:
    """Held-out decision accuracy (choice and, for markers, the marker; for containers, the
    category), overall and per label kind;
    with the optional parts also the decision given the true facts and the where-to-look quality."""
    right, loss = correct_rows(model, arrays, device)
    per_kind = {CHOICES[k]: round(float(right[arrays.kind == k].mean()), 4) for k in np.unique(arrays.kind)}
    result = {"loss": loss, "accuracy": float(right.mean()), "n": int(len(arrays)), "per_choice": per_kind}
    if model.config.cot_condition:
        result["accuracy_true_facts"] = float(correct_rows(model, arrays, device, forced=True)[0].mean())
    if model.config.where:
        result["where"] = where_quality(model, arrays, device)
    return result


@torch.no_grad()
def where_probabilities(model: StepLite, arrays: LiteArrays, device: torch.device, batch_size: int = 256) -> np.ndarray:
    """The where-to-look distributions [N, 2, GRID * GRID] the model predicts."""
    model.eval()
    out = np.zeros((len(arrays), 2, GRID * GRID), dtype=np.float32)
    for start in range(0, len(arrays), batch_size):
        rows = np.arange(start, min(start + batch_size, len(arrays)))
        out[rows] = torch.softmax(model(_tensors(arrays, rows, device))["where"], dim=-1).cpu().numpy()
    return out


def where_quality(model: StepLite, arrays: LiteArrays, device: torch.device) -> dict[str, Any]:
    """:func:`~.where.quality` of the target channel, on all rows and split by whether the target
    is known (in view or on the map) at that moment."""
    probs = where_probabilities(model, arrays, device)[:, 0]
    cells = arrays.where_cells[:, 0]
    known = arrays.known[:, 0] == 1
    return {"all": quality(probs, cells), "known": quality(probs[known], cells[known]),
            "unknown": quality(probs[~known], cells[~known])}


def _device(name: str) -> torch.device:
    if name == "cuda" or (name == "auto" and torch.cuda.is_available()):
        if not torch.cuda.is_available():
            raise UserError("device: cuda asked but torch sees no GPU", hint="device: cpu or auto")
        return torch.device("cuda")
    return torch.device("cpu")


class LiteTrainer:
    """``step-train``'s ``step_lite`` trainer: STEP-lite from scratch, the best epoch's weights kept."""

    def __init__(self, recipe: LiteTrainRecipe, context: BuildContext) -> None:
        self.recipe = recipe

    def train(self, request: TrainRequest) -> TrainOutcome:
        if request.resume or request.stop_after is not None:
            raise UserError("--resume and --stop-after are for the VLM trainer; a STEP-lite run takes minutes",
                            hint="run it again with --overwrite")
        outcome = train_lite(request.loaded, request.argv, show_progress=request.show_progress,
                             overwrite=request.overwrite)
        held = outcome.metrics["heldout"]
        return TrainOutcome(outcome.run_dir, (
            f"trained {len(outcome.losses)} epochs: loss {outcome.losses[0]:.4f} -> {outcome.losses[-1]:.4f}; "
            f"held-out accuracy {held['accuracy']:.3f} (epoch {outcome.metrics['best_epoch']})",
            f"weights: {outcome.weights} (sha256 {outcome.sha256})", f"run folder: {outcome.run_dir}"))


@dataclass
class _Fit:
    """What the epochs of one run share."""

    recipe: LiteTrainRecipe
    model: StepLite
    train: LiteArrays
    device: torch.device
    rng: np.random.Generator
    optimiser: torch.optim.Optimizer
    schedule: torch.optim.lr_scheduler.LambdaLR
    steps_per_epoch: int
    has_direction: bool
    forcing: np.random.Generator  # which rows read the true facts (its own stream: the data order is unchanged)
    choice_weights: torch.Tensor | None = None  # the kind loss's class weights (None: all alike)
    step: int = 0


def _start_folder(loaded: LoadedRecipe, argv: Sequence[str], overwrite: bool) -> TrainFolder:
    """The run folder with ``recipe.yaml`` and ``provenance.json`` written; a finished run is kept
    unless ``overwrite``, and an unfinished one starts again (STEP-lite has no resume)."""
    folder = TrainFolder(loaded.recipe.folder, outputs=(WEIGHTS_FILE,))
    if (folder.path / METRICS_FILE).exists() and not overwrite:
        raise UserError(f"{folder.path} already holds a finished STEP-lite run", hint="--overwrite, or another out_dir")
    folder.start(loaded, argv, overwrite=True)
    return folder


def _fit(recipe: LiteTrainRecipe, train: LiteArrays, config: LiteConfig, device: torch.device,
         rng: np.random.Generator) -> _Fit:
    """The network, AdamW (every parameter decays) and the cosine schedule; ``rng`` orders the data."""
    model = StepLite(config).to(device)
    optimiser = torch.optim.AdamW(weight_decay_groups(model.named_parameters(), recipe.weight_decay), lr=recipe.lr)
    steps_per_epoch = math.ceil(len(train) / recipe.batch_size)
    total = steps_per_epoch * recipe.epochs
    schedule = torch.optim.lr_scheduler.LambdaLR(optimiser, lambda s: 0.5 * (1 + math.cos(math.pi * min(s, total) / total)))
    has_direction = len(train.direction_row) > 0 and recipe.loss.stream_b > 0 and config.use_map
    forcing = np.random.default_rng([recipe.seed, 1])
    weights = None
    if config.containers and recipe.loss.container_choices != 1.0:
        weights = torch.ones(config.choices, device=device)
        weights[list(CONTAINER_ACTIONS)] = recipe.loss.container_choices
    if config.navigate and recipe.loss.navigate_choice != 1.0:
        weights = torch.ones(config.choices, device=device) if weights is None else weights
        weights[NAVIGATE] = recipe.loss.navigate_choice
    return _Fit(recipe, model, train, device, rng, optimiser, schedule, steps_per_epoch, has_direction, forcing,
                weights)


def _epoch(fit: _Fit) -> float:
    """One pass over the training rows in a fresh order; the mean training loss."""
    recipe, train, device, model = fit.recipe, fit.train, fit.device, fit.model
    model.train()
    order = fit.rng.permutation(len(train))
    d_order = fit.rng.permutation(len(train.direction_row)) if fit.has_direction else None
    epoch_loss, seen = 0.0, 0
    for b in range(fit.steps_per_epoch):
        rows = order[b * recipe.batch_size:(b + 1) * recipe.batch_size]
        batch = _tensors(train, rows, device)
        kind, marker, container = _labels(train, rows, device)
        facts = None
        if model.config.cot_condition:
            facts = true_facts(train, rows, device, fit.forcing.random(len(rows)) < recipe.cot_forcing)
        out = model(batch, facts)
        loss = _decision_loss(out, kind, marker, container, fit.choice_weights)
        if recipe.loss.cot > 0:
            loss = loss + recipe.loss.cot * _cot_loss(out, torch.from_numpy(train.known[rows]).to(device),
                                                      torch.from_numpy(train.sector[rows]).to(device))
        if model.config.where and recipe.loss.where > 0:
            loss = loss + recipe.loss.where * _where_loss(out, torch.from_numpy(train.where[rows]).to(device),
                                                          torch.from_numpy(train.where_have[rows]).to(device))
        if d_order is not None:
            loss = loss + recipe.loss.stream_b * _direction_loss(fit, d_order, len(rows), b)
        fit.optimiser.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
        fit.optimiser.step()
        fit.schedule.step()
        fit.step += 1
        epoch_loss += loss.item() * len(rows)
        seen += len(rows)
    return epoch_loss / seen


def _direction_loss(fit: _Fit, d_order: np.ndarray, rows: int, b: int) -> torch.Tensor:
    """Stream B's direction loss on half a batch of map-only questions (step ``b`` of the epoch)."""
    train, device = fit.train, fit.device
    half = max(1, rows // 2)
    picks = d_order[(np.arange(half) + b * half) % len(d_order)]
    d_batch = _tensors(train, train.direction_row[picks], device)
    d_batch["heat"] = torch.stack([torch.from_numpy(train.direction_heat[picks]).float().to(device),
                                   torch.zeros_like(d_batch["heat"][:, 1])], dim=1)
    sector = torch.from_numpy(train.direction_sector[picks]).to(device)
    return F.cross_entropy(fit.model.direction_logits(d_batch), sector)


def _check_measured(dataset: Path, *parts: LiteArrays) -> None:
    """``model.sight`` learns nothing from rows without ``meta.sight`` (a dataset made before it)."""
    missing = sum(int((part.inputs["sight"][:, 0] == 0).sum()) for part in parts)
    if missing:
        total = sum(len(part) for part in parts)
        raise UserError(f"data.dataset: {missing} of the {total} Stream A samples of {dataset} have no meta.sight "
                        "(made before step-data stored it)",
                        hint="make the dataset again with this version of step-data, or train without model.sight")


def train_lite(loaded: LoadedRecipe, argv: Sequence[str], show_progress: bool = True,
               overwrite: bool = False) -> LiteOutcome:
    """Train, evaluate every epoch, keep the best epoch's weights; returns where they are."""
    recipe = loaded.recipe
    assert isinstance(recipe, LiteTrainRecipe)
    folder = _start_folder(loaded, argv, overwrite)
    if recipe.threads:
        torch.set_num_threads(recipe.threads)
    device = _device(recipe.device)
    seed_everything(recipe.seed)
    rng = np.random.default_rng(recipe.seed)
    dataset = Path(recipe.data.dataset)
    check_not_written(dataset, "data.dataset")
    started = time.perf_counter()
    containers, navigate = recipe.model.containers, recipe.model.navigate
    initial = _initial_model(recipe)
    started_from = _init_record(recipe)
    categories = initial.config.categories if initial is not None else categories_of(dataset, containers, navigate)
    walk = recipe.data.walk_to_mapped
    search = SearchPlaces.from_vocabulary(dataset_vocabulary(dataset)) if recipe.data.search_rule else None
    train = build(dataset, recipe.data.train_part, categories, recipe.data.labels, containers, navigate, walk, search)
    held = build(dataset, recipe.data.eval_part, categories, recipe.data.labels, containers, navigate, walk, search)
    encode_s = time.perf_counter() - started
    config = LiteConfig(categories=categories, **recipe.model.model_dump())
    if config.sight:
        _check_measured(dataset, train, held)
    pinned = fingerprints(train, held, [k for k, part in LATER_INPUTS.items() if getattr(config, part)])
    fit = _fit(recipe, train, config, device, rng)
    if initial is not None:
        _check_same_network(initial.config, config, recipe)
        fit.model.load_state_dict(initial.state_dict())
    train_log = TrainLog(folder.path / LOG_FILE)
    write_atomic(train_log.path, "")
    weights = folder.path / WEIGHTS_FILE
    best, losses = -1.0, []
    train_started = time.perf_counter()
    for epoch in range(1, recipe.epochs + 1):
        losses.append(_epoch(fit))
        result = evaluate(fit.model, held, device)
        elapsed = time.perf_counter() - train_started
        train_log.append({"kind": "train", "step": fit.step, "epoch": epoch, "loss": round(losses[-1], 5),
                          "elapsed_s": round(elapsed, 1)})
        train_log.append({"kind": "eval", "step": fit.step, "epoch": epoch, "loss": round(result["loss"], 5),
                          "accuracy": round(result["accuracy"], 4), **_extra_eval(result)})
        if show_progress:
            log.info("epoch %d/%d: train loss %.4f, held-out loss %.4f, accuracy %.3f (%.0f s)", epoch, recipe.epochs,
                     losses[-1], result["loss"], result["accuracy"], elapsed)
        if result["accuracy"] > best:
            best, best_epoch, best_result = result["accuracy"], epoch, result
            digest = save(fit.model, weights, extra={"recipe": recipe.name, "epoch": epoch, "seed": recipe.seed,
                                                     "dataset": str(dataset), "heldout_accuracy": round(best, 4),
                                                     **_init_extra(started_from)})
    plot_curve(train_log.lines(), folder.path / CURVE_FILE, f"STEP-lite {recipe.name}")
    metrics = {"best_epoch": best_epoch, "heldout": best_result, "train_samples": len(train),
               "heldout_samples": len(held), "direction_samples": int(len(train.direction_row)),
               "dropped": {"train": train.dropped, "heldout": held.dropped},
               "parameters": sum(p.numel() for p in fit.model.parameters()), "encode_s": round(encode_s, 1),
               "train_s": round(time.perf_counter() - train_started, 1), "device": str(device),
               "threads": torch.get_num_threads(), "sha256": digest, "init": started_from,
               "losses": [round(x, 5) for x in losses],
               "eval_accuracy": [line["accuracy"] for line in train_log.lines() if line["kind"] == "eval"],
               "provenance": run_provenance(pinned, device)}
    folder.write_metrics(metrics)
    _export(recipe, weights)
    return LiteOutcome(folder.path, weights, digest, metrics, losses)


def _initial_model(recipe: LiteTrainRecipe) -> StepLite | None:
    """The network of ``init.weights`` (hash checked when ``init.sha256`` is given); None without ``init``."""
    if recipe.init is None:
        return None
    return load(recipe.init.weights, recipe.init.sha256, where="init.weights")


def _check_same_network(initial: LiteConfig, config: LiteConfig, recipe: LiteTrainRecipe) -> None:
    """``init.weights`` must be the network the recipe's ``model`` section describes."""
    differ = [f"model.{name}" for name in vars(config) if name != "categories"
              and getattr(initial, name) != getattr(config, name)]
    if differ:
        shown = ", ".join(f"{name} (the weights: {getattr(initial, name[6:])!r})" for name in differ)
        raise UserError(f"init.weights: {recipe.init.weights} is another network than the recipe's: {shown}",
                        hint="set those model fields as the weights have them, or start without init")


def _init_record(recipe: LiteTrainRecipe) -> dict[str, str] | None:
    """Where the run started from, with the file's hash (None: a fresh initialisation)."""
    if recipe.init is None:
        return None
    return {"weights": recipe.init.weights, "sha256": sha256(recipe.init.weights)}


def _init_extra(started_from: dict[str, str] | None) -> dict[str, str]:
    """The weights file's note of where its run started (:func:`_init_record`; nothing for a fresh
    initialisation, so such a file is the same bytes as before ``init`` existed)."""
    return {"init_sha256": started_from["sha256"]} if started_from else {}


def _extra_eval(result: dict[str, Any]) -> dict[str, float]:
    """The optional parts' figures for an eval line of train.jsonl."""
    out = {}
    if "accuracy_true_facts" in result:
        out["accuracy_true_facts"] = round(result["accuracy_true_facts"], 4)
    if "where" in result and result["where"]["unknown"].get("n"):
        out["where_mass_unknown"] = round(result["where"]["unknown"]["mass"], 4)
    return out


def _export(recipe: LiteTrainRecipe, weights: Path) -> None:
    if recipe.export:
        export = Path(recipe.export)
        export.parent.mkdir(parents=True, exist_ok=True)
        export.write_bytes(weights.read_bytes())
