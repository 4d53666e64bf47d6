"""Sweeps: many runs from one file — recipes × override grid × splits × seeds.

A sweep file::

    name: tab3
    out_dir: runs/sweeps/tab3          # default runs/sweeps/<name>
    splits: [test_unseen, test_seen]    # environment.params.split of every cell (omit: the recipes' own)
    seeds: [0, 1]                       # recipe seed of every cell (omit: the recipes' own)
    overrides: [run.workers=2]          # applied to every cell
    grid: {planner.params.max_search_turns: [4, 8]}   # optional, crossed with every cell
    cells:
      - {name: full, recipe: ../full.yaml}
      - {name: no-map, recipe: ../no-map.yaml, overrides: [run.episodes=40]}

Every combination is an ordinary run folder ``<out_dir>/<cell>[-<grid>]-<split>-s<seed>``, so
``step-run <folder>/recipe.yaml --resume`` works on one cell too. Recipe paths are relative to the
sweep file. Every cell's recipe is loaded and validated before the first episode runs. The
sweep's plan, in order, is written to ``<out_dir>/sweep.json`` (``step-report`` reads it).
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pydantic
from pydantic import BaseModel, ConfigDict, Field

from .errors import UserError
from .recipe import read_yaml, validation_error
from .run_folder import write_atomic

SWEEP_FILE = "sweep.json"


class SweepCell(BaseModel):
    """One recipe of the sweep, with its own overrides."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(pattern=r"^[A-Za-z0-9_.+-]+$", description="cell name (part of its run folder's name)")
    recipe: str = Field(description="recipe file, relative to the sweep file")
    overrides: list[str] = Field(default_factory=list, description="KEY.PATH=VALUE overrides of this cell")


class Sweep(BaseModel):
    """A sweep file."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(description="sweep name (default folder runs/sweeps/<name>)")
    description: str = Field("", description="free text")
    out_dir: str | None = Field(None, description="folder of the cells' run folders")
    splits: list[str] = Field(default_factory=list, description="environment.params.split values (empty: the recipes')")
    seeds: list[int] = Field(default_factory=list, description="recipe seeds (empty: the recipes' own)")
    overrides: list[str] = Field(default_factory=list, description="overrides applied to every cell")
    grid: dict[str, list[Any]] = Field(default_factory=dict, description="key path -> values, crossed with every cell")
    cells: list[SweepCell] = Field(min_length=1, description="the recipes to run, in report order")


@dataclass(frozen=True)
class PlannedRun:
    """One run of a sweep: its recipe file, overrides and run folder."""

    cell: str
    recipe: Path
    overrides: tuple[str, ...]
    run_dir: Path
    split: str | None
    seed: int | None
    grid: dict[str, Any]

    @property
    def label(self) -> str:
        return self.run_dir.name


def _grid_suffix(values: dict[str, Any]) -> str:
    return "-".join(f"{key.split('.')[-1]}={value}" for key, value in values.items())


def load_sweep(path: str | Path, extra_overrides: Sequence[str] = ()) -> tuple[Sweep, list[PlannedRun]]:
    """Read and validate a sweep file and expand it into its runs (in report order)."""
    source = Path(path)
    data = read_yaml(source, "")
    try:
        sweep = Sweep.model_validate(data)
    except pydantic.ValidationError as exc:
        raise validation_error(exc, {}, str(source.resolve())) from None
    names = [c.name for c in sweep.cells]
    if len(set(names)) != len(names):
        raise UserError(f"{source}: cells: two cells share a name", hint="give every cell its own name")
    out = Path(sweep.out_dir or f"runs/sweeps/{sweep.name}")
    grid_keys = list(sweep.grid)
    combos = [dict(zip(grid_keys, values)) for values in itertools.product(*sweep.grid.values())] if grid_keys else [{}]
    runs = []
    for cell in sweep.cells:
        recipe = (source.parent / cell.recipe).resolve()
        if not recipe.is_file():
            raise UserError(f"{source}: cells: {cell.name}: recipe file not found: {recipe}",
                            hint="recipe paths are relative to the sweep file")
        for combo in combos:
            for split in sweep.splits or [None]:
                for seed in sweep.seeds or [None]:
                    parts = [cell.name] + ([_grid_suffix(combo)] if combo else [])
                    parts += [split] if split else []
                    parts += [f"s{seed}"] if seed is not None else []
                    run_dir = out / "-".join(parts)
                    overrides = [*sweep.overrides, *cell.overrides, *extra_overrides]
                    overrides += [f"{k}={json.dumps(v)}" for k, v in combo.items()]  # JSON is YAML
                    overrides += [f"environment.params.split={split}"] if split else []
                    overrides += [f"seed={seed}"] if seed is not None else []
                    overrides += [f"run.out_dir={run_dir}"]
                    runs.append(PlannedRun(cell.name, recipe, tuple(overrides), run_dir, split, seed, combo))
    return sweep, runs


def write_plan(sweep: Sweep, runs: Sequence[PlannedRun], out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    plan = {
        "sweep": sweep.model_dump(mode="json"),
        "runs": [
            {"cell": r.cell, "run_dir": r.run_dir.name, "recipe": str(r.recipe), "split": r.split, "seed": r.seed,
             "grid": r.grid, "overrides": list(r.overrides)}
            for r in runs
        ],
    }
    write_atomic(out_dir / SWEEP_FILE, json.dumps(plan, indent=2) + "\n")


def is_complete(run_dir: Path) -> bool:
    """Whether a run folder holds a finished run (its metrics say ``complete``)."""
    try:
        return bool(json.loads((run_dir / "metrics.json").read_text(encoding="utf-8")).get("complete"))
    except (OSError, ValueError):
        return False
