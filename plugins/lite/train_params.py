"""The schema of a ``trainer: step_lite`` recipe (no torch import: the registry reads it cheaply)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class LiteData(_Section):
    """Where the samples come from."""

    dataset: str = Field(description="a STEP-CoT dataset folder made by step-data on train layouts")
    train_part: Literal["train", "heldout"] = Field("train", description="the part that trains")
    eval_part: Literal["train", "heldout"] = Field("heldout", description="the part that picks the best epoch")
    labels: Literal["all", "base"] = Field("all", description="base: markers replaced by the expert's base action "
                                                             "(the no-marker ablation)")
    walk_to_mapped: bool = Field(False, description="with model.navigate: the expert's marker or base-action label "
                                                    "of a state whose target is mapped, out of view and beyond reach "
                                                    "becomes a walk to the target's category (the heuristic's move)")
    search_rule: bool = Field(False, description="with model.navigate and model.containers: the search teacher's "
                                                 "labels while the object is not known are replaced by a rule over "
                                                 "what the network reads (step_plugins.lite.search_rule): walk to the "
                                                 "first mapped place of the object not walked to yet, open a "
                                                 "container once walked to it")


class LiteModelParams(_Section):
    """The network's size and input switches (see :class:`~step_plugins.lite.model.LiteConfig`)."""

    width: int = Field(32, ge=8, le=256, description="channels of the view and map encoders")
    hidden: int = Field(128, ge=16, le=2048, description="width of the trunk and heads")
    use_map: bool = Field(True, description="read the Annotated Semantic Map (false: the no-map ablation)")
    use_markers: bool = Field(True, description="choose markers (false: base actions only)")
    where: bool = Field(False, description="a where-to-look head over map cells, trained on the true instance "
                                           "positions (meta.where); each marker is scored with it")
    failure_inputs: bool = Field(False, description="read the last decision's failure code and how each recent "
                                                    "decision went")
    cot_condition: bool = Field(False, description="feed the chain-of-thought facts (known, in view, sector, where "
                                                   "to look) into the decision: the true ones in training "
                                                   "(teacher forcing), the model's own at inference")
    plan_position: bool = Field(False, description="read how many subgoals follow the current one (a navigation "
                                                   "that ends the episode, ObjectNav, stops closer)")
    visits: bool = Field(False, description="read how many earlier decisions were taken near each marker and "
                                            "near the agent (a search that remembers where it has been)")
    subgoal_age: bool = Field(False, description="read how many decisions were taken for the current subgoal "
                                                 "before this one (the search teacher opens containers after "
                                                 "exploring has not found the object)")
    search_age: bool = Field(False, description="while the subgoal's object is not known (not in view, not on "
                                                "the map), read how many of the subgoal's decisions were taken "
                                                "without knowing it; nothing once it is known")
    mapped: bool = Field(False, description="read which categories the map labels (a multi-hot over the "
                                            "vocabulary); with navigate also a bias of the destination head "
                                            "towards them")
    memory: bool = Field(False, description="read the categories walked to and opened for the current subgoal "
                                            "before this decision; with navigate also a bias of the destination "
                                            "head on those walked to")
    tilt: bool = Field(False, description="read how far the camera is tilted from the pitch the episode began "
                                          "with, in looks (from the history and its outcomes)")
    sight: bool = Field(False, description="read what the view shows by depth (step_plugins.data.sight): whether "
                                           "the target and receptacle are in view and in reach, how far, where "
                                           "in the image, and the free floor ahead; needs a dataset whose samples "
                                           "store meta.sight")
    containers: bool = Field(False, description="two more choices, open and close a container in view, and a head "
                                                "that names its category (the search teacher's openings and "
                                                "closings become labels instead of being dropped)")
    navigate: bool = Field(False, description="with containers: one more choice, walk to a category the map shows, "
                                              "and a head that names it (the search teacher's navigate labels, "
                                              "made with navigate: true, become labels instead of being dropped)")

    @model_validator(mode="after")
    def _navigate_needs_containers(self) -> LiteModelParams:
        if self.navigate and not self.containers:
            raise ValueError("model.navigate needs model.containers: true (its choice follows open and close)")
        return self


class LiteLoss(_Section):
    """Weights of the auxiliary losses next to the decision's cross-entropy."""

    cot: float = Field(0.5, ge=0.0, description="weight of the chain-of-thought heads (0: the no-CoT ablation)")
    stream_b: float = Field(0.5, ge=0.0, description="weight of Stream B's direction loss (0: the no-Stream-B ablation)")
    where: float = Field(0.5, ge=0.0, description="weight of the where-to-look loss (with model.where)")
    container_choices: float = Field(1.0, gt=0.0, description="with model.containers: the weight of the open and "
                                                              "close classes in the kind loss (the search teacher's "
                                                              "openings are about 1 % of the labels)")
    navigate_choice: float = Field(1.0, gt=0.0, description="with model.navigate: the weight of the navigate class in "
                                                            "the kind loss (only rounds made with label_navigate "
                                                            "have its labels)")


class LiteInit(_Section):
    """Weights a run starts from instead of a fresh initialisation."""

    weights: str = Field(description="a STEP-lite weights file (model.safetensors of an earlier run); its parts "
                                     "and sizes must be the recipe's model section, and its category vocabulary "
                                     "is kept")
    sha256: str | None = Field(None, description="the file's expected SHA-256 (checked when given)")


class LiteTrainRecipe(_Section):
    """A ``step-train`` recipe with ``trainer: step_lite``."""

    trainer: Literal["step_lite"] = Field(description="step_lite: train STEP-lite from scratch")
    name: str = Field(description="experiment name (default run folder runs/train/<name>)")
    seed: int = Field(0, description="seeds initialisation and the data order")
    description: str = Field("", description="free text")
    plugins: list[str] = Field(default_factory=list, description="extra modules imported first")
    data: LiteData = Field(description="the dataset and its parts")
    model: LiteModelParams = Field(default_factory=LiteModelParams, description="the network")
    loss: LiteLoss = Field(default_factory=LiteLoss, description="auxiliary loss weights")
    init: LiteInit | None = Field(None, description="start from these weights (a DAgger round's model trained "
                                                    "further on the next rounds); the optimiser and the schedule "
                                                    "start afresh. None: a fresh initialisation")
    lr: float = Field(2e-3, gt=0, description="peak learning rate (AdamW, cosine decay)")
    weight_decay: float = Field(1e-4, ge=0, description="AdamW's decoupled weight decay (every parameter)")
    batch_size: int = Field(64, ge=1, description="samples per optimiser step")
    epochs: int = Field(8, ge=1, description="passes over the training samples")
    cot_forcing: float = Field(1.0, ge=0.0, le=1.0, description="with model.cot_condition: the share of training "
                                                                "rows whose decision reads the true facts (the "
                                                                "rest read the model's own)")
    device: Literal["auto", "cpu", "cuda"] = Field("auto", description="auto: cuda when available")
    threads: int | None = Field(None, ge=1, description="CPU threads for torch (default: torch's choice)")
    out_dir: str | None = Field(None, description="run folder (default runs/train/<name>)")
    export: str | None = Field(None, description="also copy the best weights here (how the shipped file is made)")

    @model_validator(mode="after")
    def _walks_need_the_choice(self) -> LiteTrainRecipe:
        if self.data.walk_to_mapped and not self.model.navigate:
            raise ValueError("data.walk_to_mapped needs model.navigate: true (the walk is its choice)")
        if self.data.search_rule and not (self.model.navigate and self.model.containers):
            raise ValueError("data.search_rule needs model.navigate: true and model.containers: true (its walks and "
                             "openings are their choices)")
        return self

    @property
    def folder(self) -> Path:
        return Path(self.out_dir or f"runs/train/{self.name}")
