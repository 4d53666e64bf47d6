"""Reading run folders (and sweeps of them) for ``step-report``.

A *run folder* holds ``metrics.json`` (see :mod:`step_framework.run_folder`); a *sweep* is a
folder whose sub-folders are run folders. Inputs may be either, or globs of them. Runs keep the
order they were given in; a sweep's runs come in the order of their folder names.
"""

from __future__ import annotations

import glob
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..errors import UserError
from ..run_folder import EXECUTION_ONLY, METRICS_FILE, RECIPE_FILE, RESULTS_FILE, RunFolder, strip_settings
from ..types import EpisodeResult


@dataclass
class Run:
    """One run folder as the report reads it.

    Attributes:
        path: the folder.
        name: the recipe's name (the folder's name when the recipe has none).
        split: the environment's ``split`` parameter ('' when it has none).
        seed: the recipe's seed.
        oracle: the oracle settings the run used (``metrics.json``'s ``oracle``).
        metrics: ``metrics.json`` as written.
        results: the episodes of ``results.jsonl``, one per id, as :meth:`RunFolder.finished` reads them.
        settings: the recipe's settings that decide its results, but for the seed (and the name and
            description), as canonical JSON: runs alike in it are seeds of one configuration.
        planner: which planner decided (:func:`planner_label`), so that every table names it.
    """

    path: Path
    name: str
    split: str
    seed: int
    oracle: tuple[str, ...]
    metrics: dict[str, Any]
    results: list[EpisodeResult] = field(default_factory=list)
    settings: str = ""
    planner: str = ""

    @property
    def complete(self) -> bool:
        return bool(self.metrics.get("complete", True))

    @property
    def oracle_text(self) -> str:
        return ", ".join(self.oracle) or "none"


#: What may differ between the seeds of one configuration: the seed, the words, how it ran.
SEED_FREE = (("seed",), ("name",), ("description",), *EXECUTION_ONLY)


def planner_label(recipe: dict[str, Any]) -> str:
    """The recipe's planner type, with the first 8 hex digits of the weights it pins
    (``params.sha256``) or the model it loads (``params.model``'s last path part) when it names one;
    ``"—"`` when the recipe names no planner. A planner on its default weights shows its type alone
    (the run's ``provenance.json`` commit then pins them)."""
    planner = recipe.get("planner") or {}
    kind = str(planner.get("type") or "—")
    params = planner.get("params") or {}
    if params.get("sha256"):
        return f"{kind} {str(params['sha256'])[:8]}"
    if params.get("model"):
        return f"{kind} {Path(str(params['model'])).name}"
    return kind


def _read_run(folder: Path) -> Run:
    metrics_path = folder / METRICS_FILE
    try:
        metrics = json.loads(metrics_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{folder}: not a run folder (no {METRICS_FILE})",
                        hint="give run folders written by step-run, or a folder of them") from None
    except (OSError, ValueError) as exc:
        raise UserError(f"{metrics_path}: unreadable ({exc})", hint="rerun or resume that run") from None
    if not isinstance(metrics, dict) or "sr" not in metrics:
        raise UserError(f"{metrics_path}: not a metrics file (no 'sr')", hint="give run folders written by step-run")
    recipe: dict[str, Any] = {}
    recipe_path = folder / RECIPE_FILE
    if recipe_path.exists():
        try:
            recipe = yaml.safe_load(recipe_path.read_text(encoding="utf-8")) or {}
        except yaml.YAMLError as exc:
            raise UserError(f"{recipe_path}: unreadable YAML ({exc})") from None
    env_params = (recipe.get("environment") or {}).get("params") or {}
    oracle = metrics.get("oracle", recipe.get("oracle")) or []
    return Run(
        path=folder,
        name=str(recipe.get("name") or folder.name),
        split=str(env_params.get("split") or ""),
        seed=int(recipe.get("seed") or 0),
        oracle=tuple(str(o) for o in oracle),
        metrics=metrics,
        results=list(RunFolder(folder).finished().values()),  # a torn or repeated line as step-run reads it
        settings=json.dumps(strip_settings(recipe, SEED_FREE), sort_keys=True),
        planner=planner_label(recipe),
    )


def _looks_like_run(folder: Path) -> bool:
    return any((folder / name).exists() for name in (METRICS_FILE, RECIPE_FILE, RESULTS_FILE))


def _sweep_order(folder: Path) -> list[Path]:
    """A folder's sub-folders: a sweep's in its plan's order (``sweep.json``), then the rest by name."""
    from ..sweep import SWEEP_FILE

    planned: list[Path] = []
    plan = folder / SWEEP_FILE
    if plan.is_file():
        try:
            planned = [folder / run["run_dir"] for run in json.loads(plan.read_text(encoding="utf-8"))["runs"]]
        except (ValueError, KeyError, TypeError):
            planned = []
    rest = [sub for sub in sorted(folder.iterdir()) if sub not in planned]
    return [p for p in planned if p.exists()] + rest


def find_run_folders(inputs: list[str | Path]) -> list[Path]:
    """The run folders named by ``inputs`` (folders, sweeps or globs), in order, each once.

    Raises :class:`UserError` naming the path when an input matches nothing, or names a folder
    that is neither a run folder nor holds any."""
    found: list[Path] = []
    for raw in inputs:
        text = str(raw)
        matches = sorted(glob.glob(text)) if glob.has_magic(text) else [text]
        if not matches:
            raise UserError(f"{text}: matches no folder", hint="give run folders, a sweep folder, or a glob of them")
        for match in matches:
            path = Path(match)
            if not path.is_dir():
                raise UserError(f"{path}: no such folder", hint="give run folders, a sweep folder, or a glob of them")
            if _looks_like_run(path):
                found.append(path)
                continue
            cells = [sub for sub in _sweep_order(path) if sub.is_dir() and _looks_like_run(sub)]
            if not cells:
                raise UserError(f"{path}: no run folder found (no {METRICS_FILE} in it or its sub-folders)",
                                hint="give run folders written by step-run, or a folder of them")
            found.extend(cells)
    return list(dict.fromkeys(p.resolve() for p in found))


def load_runs(inputs: list[str | Path]) -> list[Run]:
    """Every run named by ``inputs`` (see :func:`find_run_folders`), read."""
    return [_read_run(folder) for folder in find_run_folders(inputs)]
