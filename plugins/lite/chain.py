"""A DAgger chain as a list of recorded steps, each checked against its record (``scripts/lite_chain.py`` runs it).

A chain file (``recipes/chains/*.yaml``) lists the steps that made a model, oldest first: each a
``step-data`` round or a ``step-train`` run, named by its record folder (``results/…``: the
frozen ``recipe.yaml`` of the run and what it wrote, ``manifest.json`` for a round,
``metrics.json`` for a training). A step runs its frozen recipe again (plus the chain's
``overrides`` for it); a round's recipe names its driver's weights and SHA-256, so a driver that
came out different is refused by ``step-data`` itself.

A step's :func:`status` compares what is on disk with the record: a round by its manifest's
counts, a training by its weights' SHA-256 (bit for bit: the same data, code, threads and kind
of CPU give the same tensors). A training the chain points at another folder of the same data
(``overrides: [data.dataset=…]``) writes that folder's name into its file's metadata; it matches
when the file, with the record's folder name there, has the recorded hash. So a chain resumes: finished steps that match are skipped, a round
cut off part way continues (``--resume``), a training cut off starts again.
"""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, Field

from step_framework.errors import UserError
from step_framework.recipe import load_recipe, merged_data, validation_error
from step_plugins.data.dataset import round_folders
from step_plugins.data.records import MANIFEST_FILE
from step_plugins.data.params import DataRecipe

from .train_params import LiteTrainRecipe
from .weights import sha256, sha256_with_extra

#: What a round's manifest must repeat exactly.
ROUND_KEYS: tuple[str, ...] = ("episodes", "counts", "samples")


class ChainStep(BaseModel):
    """One step: a round (``data``) or a training (``train``), by its record folder."""

    model_config = ConfigDict(extra="forbid")

    kind: Literal["data", "train"] = Field(description="data: a step-data round; train: a step-train run")
    record: str = Field(description="the record folder (recipe.yaml and manifest.json or metrics.json), "
                                    "relative to the repository")
    overrides: list[str] = Field(default_factory=list, description="KEY.PATH=VALUE applied to the frozen recipe")


class Chain(BaseModel):
    """A chain file: its steps in order and, optionally, the file the last training ships as."""

    model_config = ConfigDict(extra="forbid")

    description: str = Field("", description="free text")
    steps: list[ChainStep] = Field(min_length=1, description="the steps, oldest first")
    ships: str | None = Field(None, description="a weights file (relative to the repository) that must be the last "
                                                "training's weights, byte for byte")


class State(enum.Enum):
    """Where a step stands against its record."""

    NOT_MADE = "not made"  # nothing on disk
    PARTIAL = "partial"  # started, not finished
    DONE = "done"  # finished and the same as the record
    DIFFERS = "differs"  # finished, not the record's


@dataclass(frozen=True)
class Status:
    state: State
    detail: str
    sha256: str | None = None  # a finished training's weights file as it is on disk


@dataclass(frozen=True)
class Step:
    """A chain step resolved against the repository root: its recipe, output and reference."""

    index: int
    kind: str
    record: Path
    overrides: tuple[str, ...]
    out: Path  # the round folder (round-NN) or the training's run folder (relative: to the working folder)
    dataset: Path  # the folder of rounds a round writes to or a training reads
    driver: Path | None = None  # a round's planner weights (None: the teacher alone)

    @property
    def recipe(self) -> Path:
        return self.record / "recipe.yaml"

    @property
    def name(self) -> str:
        return self.out.name if self.kind == "train" else f"{self.dataset.name}/{self.out.name}"


def load_chain(path: str | Path, root: Path) -> list[Step]:
    """The steps of the chain file ``path``, their recipes resolved: records relative to ``root``,
    outputs as the recipes name them (relative ones to the working folder, where ``step-data``
    and ``step-train`` write them). A bad file is a UserError naming it and the field."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise UserError(f"{path}: cannot read the chain file: {exc}", hint="name a chain YAML file") from None
    try:
        chain = Chain.model_validate(data)
    except pydantic.ValidationError as exc:
        raise validation_error(exc, {}, str(path)) from None
    return [_resolve(i, step, root, path) for i, step in enumerate(chain.steps)]


def ships(path: str | Path) -> str | None:
    """The chain file's ``ships`` entry (validated by :func:`load_chain`)."""
    return Chain.model_validate(yaml.safe_load(Path(path).read_text(encoding="utf-8"))).ships


def _resolve(index: int, step: ChainStep, root: Path, chain_path: Path) -> Step:
    record = root / step.record
    where = f"{chain_path}: steps[{index}].record"
    if not (record / "recipe.yaml").is_file():
        raise UserError(f"{where}: {record} holds no recipe.yaml", hint="name a run's record folder")
    reference = record / (MANIFEST_FILE if step.kind == "data" else "metrics.json")
    if not reference.is_file():
        raise UserError(f"{where}: {record} holds no {reference.name}",
                        hint="a data step's record keeps manifest.json, a train step's metrics.json")
    if step.kind == "data":
        recipe = load_recipe(record / "recipe.yaml", step.overrides, DataRecipe).recipe
        assert isinstance(recipe, DataRecipe)
        if recipe.rounds_dir is None:
            raise UserError(f"{where}: {record}'s recipe is not an on-policy round (data.onpolicy is null)",
                            hint="a chain's data steps are rounds: data.onpolicy.round set")
        weights = recipe.planner.params.get("weights") if recipe.planner.params else None
        return Step(index, "data", record, tuple(step.overrides), recipe.out_dir, recipe.rounds_dir,
                    Path(weights) if weights else None)
    try:
        train = LiteTrainRecipe.model_validate(merged_data(record / "recipe.yaml", step.overrides))
    except pydantic.ValidationError as exc:
        raise validation_error(exc, {}, str(record / "recipe.yaml")) from None
    return Step(index, "train", record, tuple(step.overrides), train.folder, Path(train.data.dataset))


def _json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))


def status(step: Step) -> Status:
    """What is on disk for ``step`` against its record."""
    if step.kind == "data":
        manifest = step.out / MANIFEST_FILE
        if not manifest.is_file():
            return Status(State.PARTIAL if step.out.exists() else State.NOT_MADE, "")
        mine, reference = _json(manifest), _json(step.record / MANIFEST_FILE)
        if not mine.get("complete"):
            return Status(State.PARTIAL, "the round's manifest says it is not complete")
        differ = [key for key in ROUND_KEYS if mine.get(key) != reference.get(key)]
        if differ:
            return Status(State.DIFFERS, "manifest " + ", ".join(f"{k} {mine.get(k)} (record {reference.get(k)})"
                                                                 for k in differ))
        return Status(State.DONE, f"{sum(mine['samples'].values()):,} samples as recorded")
    weights, metrics = step.out / "model.safetensors", step.out / "metrics.json"
    if not (weights.is_file() and metrics.is_file()):
        return Status(State.PARTIAL if step.out.exists() else State.NOT_MADE, "")
    digest, recorded = sha256(weights), recorded_sha256(step)
    if digest == recorded:
        return Status(State.DONE, f"weights {digest[:12]}… as recorded", digest)
    named = _recorded_dataset(step)
    if named != str(step.dataset) and sha256_with_extra(weights, dataset=named) == recorded:
        # the chain trains on its own dataset folder where the record's run read another folder
        # of the same data: the tensors and config are the record's, the provenance names the folder
        return Status(State.DONE, f"weights {digest[:12]}…: the record's tensors (its file names dataset {named})",
                      digest)
    return Status(State.DIFFERS, f"weights {digest[:12]}… (record {str(recorded)[:12]}…)", digest)


def recorded_sha256(step: Step) -> str | None:
    """The SHA-256 of a training step's recorded weights file."""
    return _json(step.record / "metrics.json").get("sha256")


def _recorded_dataset(step: Step) -> str:
    """The dataset folder the record's own run read (its recipe without the chain's overrides)."""
    return str(LiteTrainRecipe.model_validate(merged_data(step.recipe, [])).data.dataset)


def rounds_to_train_on(steps: list[Step], step: Step) -> list[str]:
    """The round folders the chain makes in ``step``'s dataset before it (what it must train on)."""
    return [s.out.name for s in steps[:step.index] if s.kind == "data" and s.dataset == step.dataset]


def check_dataset(steps: list[Step], step: Step) -> None:
    """Before a training runs: its dataset must hold exactly the chain's earlier rounds (the
    aggregate is of every round there). A UserError says which differ."""
    there = [p.name for p in round_folders(step.dataset)] if step.dataset.is_dir() else []
    wanted = rounds_to_train_on(steps, step)
    if there != wanted:
        raise UserError(f"{step.name}: its dataset {step.dataset} holds rounds {there or 'none'}, the chain trains it "
                        f"on {wanted}",
                        hint="run the chain in order into a dataset folder of its own (the rounds' run.out_dir)")


def command(step: Step, state: State, driver_sha256: str | None = None) -> list[str]:
    """The command line (after ``step-data`` or ``step-train``) that makes ``step`` from ``state``;
    ``driver_sha256`` replaces the recorded hash of a round's driver."""
    extra = [f"planner.params.sha256={driver_sha256}"] if driver_sha256 else []
    flag = ["--resume"] if step.kind == "data" and state is State.PARTIAL else (
        ["--overwrite"] if state is State.PARTIAL else [])
    return [str(step.recipe), *step.overrides, *extra, *flag, "-q"]
