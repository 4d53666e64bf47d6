"""The small record of a run that observer hooks receive."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .run_folder import EPISODES_DIR

if TYPE_CHECKING:
    from .recipe import Recipe


@dataclass(frozen=True)
class RunInfo:
    """Which run this is: its frozen recipe, its output folder and the worker's index."""

    recipe: Recipe
    run_dir: Path
    worker: int = 0

    def episode_dir(self, episode_id: str) -> Path:
        """A folder for per-episode artefacts (recordings, logs); created on demand."""
        path = self.run_dir / EPISODES_DIR / episode_id
        path.mkdir(parents=True, exist_ok=True)
        return path
