"""The ``data:`` section of a ``step-data`` recipe, and the recipe schema that holds it."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from step_framework.recipe import Recipe
from step_plugins.vlm.params import PromptParams


class ComponentConfig(BaseModel):
    """One data engine component: its registered name and its parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: str = Field(description="registered name (see `step-run plugins`)")
    params: dict[str, Any] = Field(default_factory=dict, description="the component's parameters")


def _default_skills() -> list[ComponentConfig]:
    return [ComponentConfig(type=name) for name in ("pose", "direction", "semantic", "topology", "breakdown")]


class BetaSchedule(BaseModel):
    """How often the expert acts in round n (DAgger's β_n): ``base ** n``, or ``values[n]``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    base: float = Field(0.75, ge=0.0, le=1.0, description="β_n = base ** n (Ross et al. 2011; VLN-CE: 0.75)")
    values: list[float] | None = Field(None, description="β per round, from round 0 (replaces base)")

    @model_validator(mode="after")
    def _probabilities(self) -> BetaSchedule:
        if self.values is not None and (not self.values or any(not 0.0 <= v <= 1.0 for v in self.values)):
            raise ValueError("values must be a non-empty list of probabilities in [0, 1], one per round from round 0")
        return self

    def at(self, round_index: int) -> float:
        if self.values is not None:
            return self.values[round_index]
        return self.base**round_index


class OnPolicyConfig(BaseModel):
    """An on-policy round (DAgger): the recipe's planner (the learner) or the teacher drives,
    and the teacher labels every decision visited (docs/data.md, "On-policy rounds").

    The teacher is the privileged expert's advice from the current state once the target is
    known (in view or on the map), and ``explorer`` (a planner that is not privileged) while it is
    not, so no label depends on where an unseen object is."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    round: int = Field(1, ge=0, le=99, description="the round n: β_n of the schedule, folder round-NN")
    beta: BetaSchedule = Field(default_factory=BetaSchedule, description="the expert's share of the acting per round")
    mix: Literal["episode", "step"] = Field(
        "episode", description="who acts is drawn once per episode (β of the episodes) or at every decision")
    explorer: ComponentConfig = Field(
        default_factory=lambda: ComponentConfig(type="heuristic", params={"navigate": False}),
        description="the search teacher while the target is unknown: a planner that is not privileged")
    known_radius_m: float = Field(
        1.0, gt=0.0, description="an instance counts as on the map when a label of its category lies this close (m)")
    label_navigate: bool = Field(
        False, description="the search teacher's `navigate <category>` decisions are labels too (for a learner "
                           "with that choice, STEP-lite's model.navigate; the explorer then needs navigate: true); "
                           "false: they give no label, the paper's action space")

    @model_validator(mode="after")
    def _round_in_schedule(self) -> OnPolicyConfig:
        values = self.beta.values
        if values is not None and self.round >= len(values):
            raise ValueError(f"beta.values has {len(values)} entries (rounds 0-{len(values) - 1}); round {self.round} "
                             "needs one more")
        return self

    @property
    def expert_share(self) -> float:
        """β of this round."""
        return self.beta.at(self.round)

    @property
    def folder(self) -> str:
        return f"round-{self.round:02d}"


class DataConfig(BaseModel):
    """How expert trajectories become samples (STEP-CoT, paper Sec. 3.3).

    Defaults, and why:

    * ``keyframes: every`` — every low-level step of the expert is a keyframe. Our train split
      is small (hundreds of trajectories, not ALFRED's 21k), so every step is kept;
      ``decisions`` keeps only the steps a planner that followed the labels would be asked at
      (after a marker it is asked again where the walk ends), the inference distribution.
    * ``lookahead: 8`` (Δ, low-level steps) — markers reach 3 m ahead, and 8 steps of an
      expert that mixes 0.25 m moves with turns cover about 1–2 m: the farthest future pose
      the current view still shows a marker for.
    * ``marker_tolerance_m: 0.3`` — a future pose "projects onto" a marker when its floor
      point lies within 0.3 m of the marker's floor point (markers sit on a 0.25 m grid of
      visible floor, then are thinned; 0.3 m is one grid step plus slack). Markers are drawn
      only on floor the view shows, so a match is a visible target.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    keyframes: Literal["every", "decisions"] = Field("every", description="which expert steps become samples")
    stride: int = Field(1, ge=1, description="with keyframes=every: keep every stride-th movement step")
    lookahead: int = Field(8, ge=1, le=200, description="Δ of eq. 9, in low-level steps")
    marker_tolerance_m: float = Field(
        0.3, gt=0.0, le=2.0, description="how close a future floor point must be to a marker (m)"
    )
    min_marker_distance_m: float = Field(
        0.2, ge=0.0, description="a marker label needs the future pose this far from the current one (m)"
    )
    prompt: PromptParams = Field(
        default_factory=PromptParams, description="the planner prompt switches the samples train (as qwen_vl's)"
    )
    teacher: ComponentConfig = Field(
        default_factory=lambda: ComponentConfig(type="template"), description="writes the chain of thought"
    )
    judge: ComponentConfig | None = Field(
        default_factory=lambda: ComponentConfig(type="rules"), description="audits the teacher's text (null: off)"
    )
    skills: list[ComponentConfig] = Field(default_factory=_default_skills, description="Stream B generators")
    heldout_fraction: float = Field(0.2, ge=0.0, lt=1.0, description="share of episodes held out (the paper trains on 80 %)")
    shard_samples: int = Field(5000, ge=1, description="samples per canonical JSONL shard")
    keep_failed_episodes: bool = Field(False, description="keep samples of episodes the expert did not finish")
    onpolicy: OnPolicyConfig | None = Field(
        None, description="an on-policy round: the recipe's planner drives, the teacher labels (null: the expert)")


class DataRecipe(Recipe):
    """A ``step-data`` recipe: an ordinary recipe (the expert and the perception stack) plus ``data``."""

    data: DataConfig = Field(default_factory=DataConfig)

    @property
    def out_dir(self) -> Path:
        """The run folder: ``run.out_dir``, or its ``round-NN`` folder in an on-policy round
        (``run.out_dir`` then holds every round and their aggregate)."""
        base = super().out_dir
        return base / self.data.onpolicy.folder if self.data.onpolicy is not None else base

    @property
    def rounds_dir(self) -> Path | None:
        """The folder of the rounds and their aggregate (None unless on-policy)."""
        return super().out_dir if self.data.onpolicy is not None else None
