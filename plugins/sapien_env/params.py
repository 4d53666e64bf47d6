"""Parameters of the ``sapien`` environment (importable without SAPIEN or numpy)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .instructions import TASK_TYPES

CACHE_ENV = "STEP_CACHE_DIR"


def step_cache_root() -> Path:
    """Where the plugin caches what it derives: ``$STEP_CACHE_DIR``, else ``~/.cache/step``."""
    root = os.environ.get(CACHE_ENV)
    return Path(root) if root else Path.home() / ".cache" / "step"


#: The splits (ALFRED's five, plus ``custom``) and what each is for.
SPLITS: dict[str, str] = {
    "train": "training and tuning: 200 layouts",
    "valid_seen": "tuning: train layouts, new placements and tasks",
    "valid_unseen": "tuning: layouts never in train, reserved phrasings too",
    "test_seen": "reporting only: train layouts, new placements and tasks",
    "test_unseen": "reporting only: layouts never in train or valid, reserved phrasings too",
    "custom": "debugging: layout seeds seed_start ... seed_start+episodes-1",
}
#: Splits on train layouts; their instructions never use the reserved phrasings.
SEEN_SPLITS: frozenset[str] = frozenset({"train", "valid_seen", "test_seen"})
#: Episodes per split when ``episodes`` is not given (test: 25 per task type).
DEFAULT_SIZES = {"train": 200, "valid_seen": 40, "valid_unseen": 40, "test_seen": 200, "test_unseen": 200, "custom": 20}
PITCH_RANGE = (-30.0, 60.0)
PITCH_STEP = 15.0


@dataclass(frozen=True)
class SimConfig:
    """Camera and motion settings of a simulation."""

    width: int = 320
    height: int = 240
    hfov_deg: float = 90.0
    eye_height: float = 1.5
    rotate_step_deg: float = 90.0
    reach_m: float = 1.5

    @property
    def min_visible_pixels(self) -> int:
        """Pixels an instance needs in the view to count as visible (4 at 320×240)."""
        return max(3, round(self.width * self.height / 19200))


class SapienEnvParams(BaseModel):
    """Parameters of the SAPIEN household benchmark (environment ``sapien``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    split: Literal["train", "valid_seen", "valid_unseen", "test_seen", "test_unseen", "custom"] = Field(
        default="valid_unseen",
        description="which split to run: " + "; ".join(f"{name}: {use}" for name, use in SPLITS.items())
        + " (tune on train and valid only, report test)",
    )
    episodes: int | None = Field(
        default=None, ge=1,
        description="episodes in the split (default: " + ", ".join(f"{n} {k}" for n, k in DEFAULT_SIZES.items()) + ")",
    )
    seed_start: int = Field(default=0, ge=0, description="first layout seed of a custom split")
    task_types: tuple[str, ...] = Field(default=TASK_TYPES, description="task types to generate, cycled in order")
    rooms_min: int = Field(default=1, ge=1, le=4, description="fewest rooms of an apartment")
    rooms_max: int = Field(default=4, ge=1, le=4, description="most rooms of an apartment")
    width: int = Field(default=320, ge=32, le=2048, description="image width (pixels)")
    height: int = Field(default=240, ge=32, le=2048, description="image height (pixels)")
    hfov: float = Field(default=90.0, gt=20.0, lt=150.0, description="horizontal field of view (degrees)")
    eye_height: float = Field(default=1.5, ge=0.6, le=2.0, description="camera height above the floor (m)")
    pitch: float = Field(default=30.0, description="initial downward camera pitch (degrees; -30..60 in 15° steps)")
    rotate_step_deg: float = Field(default=90.0, description="RotateLeft/Right angle (degrees; 15, 30, 45 or 90)")
    reach_m: float = Field(default=1.5, gt=0.3, le=3.0, description="interaction reach (m, ALFRED: 1.5)")
    max_expert_steps: int = Field(default=600, ge=10, description="expert actions allowed when verifying a task")
    verify: bool = Field(default=True, description="keep only tasks the expert solves in the simulator (gives L*)")
    episodes_dir: str | None = Field(
        default="auto",
        description="folder for split episode files; 'auto' = $STEP_CACHE_DIR/sapien_env or "
        "~/.cache/step/sapien_env; null = generate in memory every time",
    )

    @field_validator("task_types")
    @classmethod
    def _known_types(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        unknown = [t for t in value if t not in TASK_TYPES]
        if unknown or not value:
            raise ValueError(f"unknown task types {unknown}; choose from {', '.join(TASK_TYPES)}")
        return tuple(value)

    @field_validator("pitch")
    @classmethod
    def _pitch(cls, value: float) -> float:
        if not PITCH_RANGE[0] <= value <= PITCH_RANGE[1] or value % PITCH_STEP:
            raise ValueError(f"pitch must be a multiple of 15 in [{PITCH_RANGE[0]:.0f}, {PITCH_RANGE[1]:.0f}]")
        return value

    @field_validator("rotate_step_deg")
    @classmethod
    def _rotate(cls, value: float) -> float:
        if value not in (15.0, 30.0, 45.0, 90.0):
            raise ValueError("rotate_step_deg must be 15, 30, 45 or 90 (it has to divide 90)")
        return value

    @model_validator(mode="after")
    def _rooms(self) -> SapienEnvParams:
        if self.rooms_min > self.rooms_max:
            raise ValueError(f"rooms_min ({self.rooms_min}) is larger than rooms_max ({self.rooms_max})")
        return self

    def sim_config(self) -> SimConfig:
        return SimConfig(self.width, self.height, self.hfov, self.eye_height, self.rotate_step_deg, self.reach_m)

    def cache_dir(self) -> Path | None:
        if self.episodes_dir is None or self.episodes_dir == "":
            return None
        if self.episodes_dir != "auto":
            return Path(self.episodes_dir).expanduser()
        return step_cache_root() / "sapien_env"
