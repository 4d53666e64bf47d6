"""The ``data:`` section of a ``step-data`` recipe, and the recipe schema that holds it."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from step_framework.recipe import Recipe
from step_plugins.vlm.params import PromptParams


class ComponentConfig(BaseModel):
    """One data engine component: its registered name and its parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    type: str = Field(description="registered name (see `step-run plugins`)")
    params: dict[str, Any] = Field(default_factory=dict, description="the component's parameters")


def _default_skills() -> list[ComponentConfig]:
    return [ComponentConfig(type=name) for name in ("pose", "direction", "semantic", "topology", "breakdown")]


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


class DataRecipe(Recipe):
    """A ``step-data`` recipe: an ordinary recipe (the expert and the perception stack) plus ``data``."""

    data: DataConfig = Field(default_factory=DataConfig)
