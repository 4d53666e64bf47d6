"""A run's folder: frozen recipe, provenance, results appended atomically, metrics.

Layout::

    runs/<name>/
      recipe.yaml       the resolved recipe: `step-run runs/<name>/recipe.yaml` reproduces the run
      provenance.json   package versions, git commit, command line, host, start time
      results.jsonl     one line per finished episode (appended with a single write + fsync)
      metrics.json      summary metrics (rewritten atomically after every episode)
      run.log           a line per episode, tracebacks of errors
      episodes/<id>/    per-episode artefacts of observer plugins; with ``run.record: true``:
        episode.json      the episode's public record (id, instruction, task type, scene)
        decisions.jsonl   one line per planner decision (see ``plugins/recorder``)
        view_<nnn>.png    the prompted view of decision nnn; map_<nnn>.png its rendered map
        decision_<nnn>.png, episode.mp4   the composite frame and the episode video
      .lock             held by the command writing here (:mod:`step_framework.folder_lock`)

Every write goes through :mod:`step_framework.disk`: on a full disk it raises ``DiskFull`` (one
message, exit 2) and leaves no temporary file.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Collection, Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

from .disk import DiskFull, NO_SPACE, append_bytes, folder_bytes, size_text, write_bytes
from .errors import UserError
from .types import EpisodeResult

RECIPE_FILE = "recipe.yaml"
PROVENANCE_FILE = "provenance.json"
RESULTS_FILE = "results.jsonl"
METRICS_FILE = "metrics.json"
LOG_FILE = "run.log"
EPISODES_DIR = "episodes"
#: In ``episodes/<id>/`` of a recorded run (written by the recorder, read by ``step-view``).
EPISODE_FILE = "episode.json"
DECISIONS_FILE = "decisions.jsonl"

#: Settings that change how a run is executed but not its results; a resumed run may differ in them.
EXECUTION_ONLY = (
    ("run", "workers"), ("run", "threads"), ("run", "backend"), ("run", "address"), ("run", "episodes"), ("run", "record"),
    ("run", "out_dir"),
)

#: Distributions whose versions every provenance file records (besides the plugins').
TRACKED_DISTRIBUTIONS = (
    "step-framework",
    "numpy",
    "pydantic",
    "pluggy",
    "PyYAML",
    "sapien",
    "torch",
    "transformers",
    "tokenizers",
    "scikit-fmm",
    "opencv-python-headless",
    "gymnasium",
    "ray",
)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so a reader never sees a half-written file; a full disk raises
    :class:`~step_framework.disk.DiskFull` and leaves no temporary file."""
    write_bytes(path, text.encode("utf-8"))


class RunLog(logging.FileHandler):
    """``run.log``'s handler: silent when the disk is full (the next write of a result or of the
    metrics stops the run and says so), as noisy as any handler about other failures."""

    def handleError(self, record: logging.LogRecord) -> None:  # noqa: N802 (logging's name)
        error = sys.exc_info()[1]
        if isinstance(error, OSError) and error.errno in NO_SPACE:
            return
        super().handleError(record)


def _versions(extra: Iterable[str]) -> dict[str, str]:
    found = {}
    for name in dict.fromkeys([*TRACKED_DISTRIBUTIONS, *extra]):
        if not name:
            continue
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return found


def _git_state(directory: Path) -> dict[str, Any]:
    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=directory, capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": commit, "dirty": dirty}


def provenance(plugin_distributions: Iterable[str], argv: list[str]) -> dict[str, Any]:
    """What is needed to rebuild the software side of a run."""
    package_dir = Path(__file__).resolve().parent
    return {
        "command": argv,
        "cwd": os.getcwd(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": socket.gethostname(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": _versions(plugin_distributions),
        "git": _git_state(package_dir),
    }


def strip_settings(data: dict[str, Any], paths: Iterable[tuple[str, ...]]) -> dict[str, Any]:
    """A copy of the recipe ``data`` without the settings at ``paths`` (key paths)."""
    data = json.loads(json.dumps(data))
    for path in paths:
        node = data
        for key in path[:-1]:
            node = node.get(key, {})
        node.pop(path[-1], None)
    return data


class RunFolder:
    """Creates and appends to one run's folder."""

    def __init__(self, path: Path) -> None:
        self.path = path

    @property
    def results_path(self) -> Path:
        return self.path / RESULTS_FILE

    def has_results(self) -> bool:
        return self.results_path.exists() and self.results_path.stat().st_size > 0

    def prepare(self, recipe: dict[str, Any], prov: dict[str, Any], resume: bool, overwrite: bool) -> None:
        """Create the folder, or check that a resumed one holds the same recipe.

        A folder without results counts as fresh. On resume the original provenance is kept
        and this start is appended to its ``resumed`` list.
        """
        recipe_path = self.path / RECIPE_FILE
        provenance_path = self.path / PROVENANCE_FILE
        if self.path.exists() and not self.path.is_dir():
            raise UserError(f"run.out_dir {self.path} is a file", hint="choose a folder with run.out_dir=...")
        if self.has_results() and overwrite:
            for name in (RESULTS_FILE, METRICS_FILE, RECIPE_FILE, PROVENANCE_FILE, LOG_FILE):
                (self.path / name).unlink(missing_ok=True)
            shutil.rmtree(self.path / EPISODES_DIR, ignore_errors=True)
        elif self.has_results() and not resume:
            raise UserError(
                f"run folder {self.path} already holds a run",
                hint="pass --resume to finish it, --overwrite to start again, "
                "or choose another folder with run.out_dir=...",
            )
        elif self.has_results():
            self._check_same_recipe(recipe_path, recipe)
            try:
                previous = json.loads(provenance_path.read_text(encoding="utf-8"))
                prov = {**previous, "resumed": [*previous.get("resumed", []), prov]}
            except (OSError, ValueError):
                pass
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            write_atomic(recipe_path, yaml.safe_dump(recipe, sort_keys=False, allow_unicode=True))
            write_atomic(provenance_path, json.dumps(prov, indent=2) + "\n")
        except OSError as exc:
            raise UserError(
                f"cannot write the run folder {self.path}: {exc.strerror or exc}",
                hint="choose a writable folder with run.out_dir=...",
            ) from exc

    def _check_same_recipe(self, recipe_path: Path, recipe: dict[str, Any]) -> None:
        try:
            stored = yaml.safe_load(recipe_path.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise UserError(
                f"cannot resume {self.path}: its {RECIPE_FILE} is missing or unreadable ({exc})",
                hint="a folder without its recipe cannot be resumed safely; use --overwrite or another run.out_dir",
            ) from exc
        if not isinstance(stored, dict):
            raise UserError(f"cannot resume {self.path}: its {RECIPE_FILE} is not a recipe", hint="use --overwrite")
        differ = _differences(strip_settings(stored, EXECUTION_ONLY), strip_settings(recipe, EXECUTION_ONLY))
        if differ:
            shown = ", ".join(differ[:6]) + (" …" if len(differ) > 6 else "")
            raise UserError(
                f"cannot resume {self.path}: the recipe differs from its {RECIPE_FILE} at {shown}",
                hint="resume with the same recipe and overrides (compare with --print-recipe), "
                "or pick another run.out_dir",
            )

    def finished(self) -> dict[str, EpisodeResult]:
        """Results already written, by episode id (a torn last line is ignored)."""
        done: dict[str, EpisodeResult] = {}
        if not self.results_path.exists():
            return done
        for line in self.results_path.read_text(encoding="utf-8").splitlines():
            try:
                data = json.loads(line)
                result = EpisodeResult.from_dict(data)
            except (json.JSONDecodeError, TypeError, AttributeError):
                continue  # a torn or foreign line
            done[result.episode_id] = result
        return done

    def append(self, result: EpisodeResult) -> None:
        """Append one result as a single write, flushed to disk before returning."""
        line = (json.dumps(result.to_dict(), default=_jsonable) + "\n").encode("utf-8")
        self._repair_torn_tail()
        append_bytes(self.results_path, line)

    def full_disk(self, stop: DiskFull, finished: Collection[str], total: int) -> DiskFull:
        """``stop`` saying what is kept (``finished``: the ids written) and about how much more room
        the rest of the run needs, at the bytes per finished episode so far."""
        kept = (f"kept: {len(finished)} finished episode(s) in {self.results_path} (--resume rewrites {METRICS_FILE})"
                if finished else f"no episode had finished in {self.path}")
        left = total - len(finished)
        if finished and left > 0:
            episodes = self.path / EPISODES_DIR
            partial = [d for d in episodes.iterdir() if d.name not in finished] if episodes.is_dir() else []
            used = folder_bytes(self.path) - sum(folder_bytes(d) for d in partial)
            per_episode = used // len(finished)
            kept += (f"; the {left} episode(s) left need about {size_text(per_episode * left)} more "
                     f"({size_text(per_episode)} per finished episode)")
        return stop.keeping(kept)

    def _repair_torn_tail(self) -> None:
        """Drop a partial last line left by a killed process, so the next line starts clean."""
        path = self.results_path
        if not path.exists() or path.stat().st_size == 0:
            return
        with open(path, "rb+") as fh:
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) == b"\n":
                return
            data = path.read_bytes()
            fh.truncate(data.rfind(b"\n") + 1)

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        write_atomic(self.path / METRICS_FILE, json.dumps(metrics, indent=2, default=_jsonable) + "\n")


def _differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    """Dotted key paths where two nested mappings differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        found: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            found += _differences(a.get(key), b.get(key), f"{prefix}{key}.")
        return found
    return [] if a == b else [prefix.rstrip(".") or "(top level)"]


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")
