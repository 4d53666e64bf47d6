"""A run folder as the viewer shows it: per-episode results, outcome, failure mode, decisions.

Reads ``results.jsonl`` and, where the run was recorded (``run.record: true``), each episode's
``episode.json`` and ``decisions.jsonl``. Nothing here needs the simulator or the plugins.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml

from ..errors import UserError
from ..run_folder import (
    DECISIONS_FILE,
    EPISODE_FILE,
    EPISODES_DIR,
    METRICS_FILE,
    RECIPE_FILE,
    RESULTS_FILE,
)

OUTCOMES = ("success", "fail", "error", "unfinished")


def _read_jsonl(path: Path) -> list[dict[str, Any]]:
    rows = []
    if not path.exists():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # a torn last line of a run that was killed
        if isinstance(row, dict):
            rows.append(row)
    return rows


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def outcome(result: dict[str, Any] | None) -> str:
    """``success``, ``fail``, ``error`` (the episode raised) or ``unfinished`` (no result yet)."""
    if result is None:
        return "unfinished"
    if result.get("error"):
        return "error"
    return "success" if result.get("success") else "fail"


def _error_summary(error: str) -> str:
    lines = [line.strip() for line in error.strip().splitlines() if line.strip()]
    last = lines[-1] if lines else "error"
    return last.split(":", 1)[0] if ":" in last else last


def failure_mode(result: dict[str, Any] | None) -> str:
    """A result's failure mode: its own ``failure_mode`` field where it has one, else a simple one.

    The simple one is ``error: <exception type>`` for an episode that raised, the stop reason for
    a failed one (``stop``, ``subgoals_done``, ``max_steps``, ``max_failed_actions``, …), with
    ``, partial`` when some goal conditions were met; ``''`` for a success.
    """
    if result is None:
        return "unfinished"
    for holder in (result, result.get("extra") or {}):
        given = holder.get("failure_mode")
        if isinstance(given, str) and given:
            return given
    if result.get("error"):
        return f"error: {_error_summary(str(result['error']))}"
    if result.get("success"):
        return ""
    mode = str(result.get("stop_reason") or "unknown")
    if result.get("conditions_met"):
        mode += ", partial"
    return mode


def png_size(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG's header, without decoding it; None if it is not a PNG."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(24)
    except OSError:
        return None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _images(line: dict[str, Any], folder: Path) -> tuple[dict[str, str], dict[str, list[int]]]:
    """The decision's image files that exist (paths relative to the run folder) and their sizes."""
    found, sizes = {}, {}
    for key, name in (line.get("images") or {}).items():
        if isinstance(name, str) and (folder / name).is_file():
            found[key] = f"{EPISODES_DIR}/{folder.name}/{name}"
            size = png_size(folder / name)
            if size:
                sizes[key] = list(size)
    return found, sizes


def load_run(run_dir: Path) -> dict[str, Any]:
    """Everything the page shows about the run in ``run_dir``; a :class:`UserError` if it is not one."""
    if not run_dir.is_dir():
        what = "does not exist" if not run_dir.exists() else "is not a folder"
        raise UserError(f"{run_dir} {what}", hint="step-view RUN_FOLDER (a folder step-run wrote, e.g. runs/full)")
    if not (run_dir / RESULTS_FILE).exists() and not (run_dir / RECIPE_FILE).exists():
        raise UserError(
            f"{run_dir} is not a run folder (it has no {RESULTS_FILE} and no {RECIPE_FILE})",
            hint="step-view RUN_FOLDER (a folder step-run wrote, e.g. runs/full)",
        )
    try:
        recipe = yaml.safe_load((run_dir / RECIPE_FILE).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        recipe = None
    recipe = recipe if isinstance(recipe, dict) else {}
    results = {str(r.get("episode_id")): r for r in _read_jsonl(run_dir / RESULTS_FILE) if "episode_id" in r}
    episodes_root = run_dir / EPISODES_DIR
    recorded = sorted(p for p in episodes_root.iterdir() if p.is_dir()) if episodes_root.is_dir() else []
    folders = {p.name: p for p in recorded}
    order = list(results) + [name for name in folders if name not in results]
    episodes = []
    for episode_id in order:
        result = results.get(episode_id)
        folder = folders.get(episode_id)
        header = (_read_json(folder / EPISODE_FILE) if folder else None) or {}
        decisions = []
        if folder is not None:
            for line in _read_jsonl(folder / DECISIONS_FILE):
                images, sizes = _images(line, folder)
                decisions.append({**line, "images": images, "image_sizes": sizes})
        episodes.append({
            "episode_id": episode_id,
            "task_type": (result or {}).get("task_type") or header.get("task_type") or "",
            "instruction": header.get("instruction", ""),
            "scene_id": header.get("scene_id", ""),
            "outcome": outcome(result),
            "failure_mode": failure_mode(result),
            "result": result,
            "recorded": bool(decisions),
            "decisions": decisions,
        })
    return {
        "run_dir": str(run_dir),
        "name": recipe.get("name") or run_dir.name,
        "description": recipe.get("description") or "",
        "record": bool((recipe.get("run") or {}).get("record", False)),
        "metrics": _read_json(run_dir / METRICS_FILE) or {},
        "episodes": episodes,
        "recorded_episodes": sum(e["recorded"] for e in episodes),
    }
