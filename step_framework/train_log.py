"""A training run's outputs, for every ``step-train`` trainer: its folder (``recipe.yaml`` and
``provenance.json`` written as a run's are), ``train.jsonl`` (one line per step or epoch, plus
eval lines), the PNG loss curve and the progress line."""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from .disk import append_bytes, stop_when_full
from .errors import UserError
from .folder_lock import FolderLock
from .progress import clock
from .recipe import LoadedRecipe
from .run_folder import METRICS_FILE, RunFolder, provenance, write_atomic

LOG_FILE = "train.jsonl"
CURVE_FILE = "loss.png"


class TrainFolder(RunFolder):
    """A training run's folder: ``train.jsonl`` plays the part of ``results.jsonl``.

    :param outputs: the trainer's own files and folders in it (checkpoints, weights), removed
        with the log, the curve and ``metrics.json`` when a run starts again (``--overwrite``).

    :meth:`start` locks the folder (:class:`~step_framework.folder_lock.FolderLock`) until this
    process ends: a second trainer on it stops at once, naming the first.
    """

    def __init__(self, path: Path, outputs: Sequence[str] = ()) -> None:
        super().__init__(path)
        self.outputs = tuple(outputs)
        self._lock: FolderLock | None = None

    @property
    def results_path(self) -> Path:
        return self.path / LOG_FILE

    def clear(self) -> None:
        """Remove what an earlier run wrote (its recipe and provenance are rewritten by :meth:`start`)."""
        for name in (LOG_FILE, CURVE_FILE, METRICS_FILE, *self.outputs):
            target = self.path / name
            if target.is_dir():
                shutil.rmtree(target, ignore_errors=True)
            else:
                target.unlink(missing_ok=True)

    def start(self, loaded: LoadedRecipe, argv: Sequence[str], resume: bool = False, overwrite: bool = False,
              distributions: Sequence[str] = ("step-framework",)) -> None:
        """Clear (``overwrite``) or check (``resume``) the folder, then write ``recipe.yaml`` and
        ``provenance.json`` as :meth:`RunFolder.prepare` does for ``step-run``. Mistakes name the
        training recipe's ``out_dir`` key."""
        if self._lock is None:  # held until this process ends: the trainer writes here to its last step
            command = argv[0] if argv else Path(sys.argv[0]).name
            self._lock = FolderLock(self.path, setting="out_dir", command=command).acquire()
        if overwrite and self.has_results():
            self.clear()
        try:
            self.prepare(loaded.to_dict(), provenance(list(distributions), list(argv)), resume, overwrite)
        except UserError as exc:  # the run folder's words name step-run's key
            raise UserError(exc.message.replace("run.out_dir", "out_dir"),
                            exc.hint.replace("run.out_dir", "out_dir")) from None


class TrainLog:
    """Appends lines to ``train.jsonl``, each one write flushed to disk."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def lines(self) -> list[dict[str, Any]]:
        if not self.path.exists():
            return []
        found = []
        for line in self.path.read_text(encoding="utf-8").splitlines():
            try:
                found.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a torn last line
        return found

    def steps(self) -> list[dict[str, Any]]:
        return [line for line in self.lines() if line.get("kind") == "train"]

    def keep_until(self, step: int) -> None:
        """Drop every line after optimiser step ``step`` (what a killed run logged past its checkpoint)."""
        kept = [line for line in self.lines() if line.get("step", 0) <= step]
        write_atomic(self.path, "".join(json.dumps(line) + "\n" for line in kept))

    def append(self, line: dict[str, Any]) -> None:
        append_bytes(self.path, (json.dumps(line) + "\n").encode("utf-8"))


def plot_curve(lines: list[dict[str, Any]], path: Path, title: str) -> None:
    """Training loss per step and held-out loss (and label accuracy) at each evaluation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    train = [line for line in lines if line.get("kind") == "train"]
    evals = [line for line in lines if line.get("kind") == "eval" and line.get("loss") is not None]
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    ax.plot([t["step"] for t in train], [t["loss"] for t in train], label="train loss", color="tab:blue")
    if evals:
        ax.plot([e["step"] for e in evals], [e["loss"] for e in evals], "o-", label="held-out loss",
                color="tab:orange")
    ax.set_xlabel("optimiser step")
    ax.set_ylabel("loss (per supervised token)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    accuracy = [e for e in evals if e.get("accuracy") is not None]
    if accuracy:
        right = ax.twinx()
        right.plot([e["step"] for e in accuracy], [e["accuracy"] for e in accuracy], "s--", color="tab:green",
                   label="held-out label accuracy")
        right.set_ylim(0, 1)
        right.set_ylabel("label accuracy")
        right.legend(loc="upper center")
    ax.legend(loc="upper right")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.png")
    try:
        with stop_when_full(path, 0):
            fig.savefig(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


class StepProgress:
    """One redrawn line on a terminal (a line per step elsewhere): steps, loss, tokens/s, ETA."""

    def __init__(self, total: int, start: int, stream: TextIO | None = None, enabled: bool = True) -> None:
        self.total, self.start = total, start
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.interactive = enabled and self.stream.isatty()
        self._began = time.monotonic()

    def update(self, step: int, loss: float, tokens_per_s: float, lr: float) -> None:
        if not self.enabled:
            return
        width = 24
        filled = int(width * step / self.total) if self.total else width
        elapsed = time.monotonic() - self._began
        done = step - self.start
        eta = elapsed / done * (self.total - step) if done else 0.0
        text = (f"[{'#' * filled}{'-' * (width - filled)}] step {step}/{self.total} loss {loss:.4f} "
                f"lr {lr:.2e} {tokens_per_s:,.0f} tok/s elapsed {clock(elapsed)} ETA {clock(eta)}")
        self.stream.write(("\r" + text) if self.interactive else text + "\n")
        self.stream.flush()

    def note(self, text: str) -> None:
        if self.enabled:
            self.stream.write(("\n" if self.interactive else "") + text + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.interactive:
            self.stream.write("\n")
            self.stream.flush()
