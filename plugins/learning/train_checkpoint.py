"""Resumable checkpoints: what an exact resume needs, written so a kill never leaves half of one.

A checkpoint is a folder ``checkpoints/step-NNNNNN/`` holding

* ``trainable.pt`` — the trained parameters only (the frozen ones come from the base checkpoint),
* ``optimizer.pt`` and ``scheduler.pt`` — AdamW's moments and the schedule's position,
* ``rng-rank<R>.pt`` — each process's Python, NumPy and torch (CPU and CUDA) generator states,
* ``state.json`` — the optimiser step done (the data order is a function of the seed and the
  step, so the step is the data position).

It is written under ``step-NNNNNN.tmp`` and renamed when complete; only complete folders count.

Loading never runs code from the files: every ``.pt`` file is read with ``weights_only=True``,
which builds tensors, containers and plain values only, plus the few NumPy types that
``numpy.random.get_state()`` pickles (:data:`ALLOWED_GLOBALS`, as transformers' trainer allows
for its RNG files). A file that needs anything else is refused with a :class:`UserError`.
"""

from __future__ import annotations

import json
import pickle
import random
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy._core.multiarray import _reconstruct

from step_framework.errors import UserError

#: What an RNG file may hold besides tensors and plain values: NumPy's generator state array.
ALLOWED_GLOBALS = (_reconstruct, np.ndarray, np.dtype, type(np.dtype(np.uint32)))

CHECKPOINTS_DIR = "checkpoints"
STATE_FILE = "state.json"


def rng_state() -> dict[str, Any]:
    state = {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def checkpoint_dir(run_dir: Path, step: int) -> Path:
    return run_dir / CHECKPOINTS_DIR / f"step-{step:06d}"


def latest(run_dir: Path) -> Path | None:
    """The newest complete checkpoint of a run folder."""
    root = run_dir / CHECKPOINTS_DIR
    if not root.is_dir():
        return None
    done = sorted(p for p in root.glob("step-*") if p.is_dir() and not p.name.endswith(".tmp")
                  and (p / STATE_FILE).is_file())
    return done[-1] if done else None


def staging(run_dir: Path, step: int) -> Path:
    """The folder a checkpoint is written into before :func:`publish` renames it."""
    tmp = checkpoint_dir(run_dir, step).with_name(f"step-{step:06d}.tmp")
    return tmp


def save_rank_state(tmp: Path, rank: int) -> None:
    torch.save(rng_state(), tmp / f"rng-rank{rank}.pt")


def save_main_state(tmp: Path, trainable: dict[str, torch.Tensor], optimizer: dict[str, Any],
                    scheduler: dict[str, Any], state: dict[str, Any]) -> None:
    torch.save(trainable, tmp / "trainable.pt")
    torch.save(optimizer, tmp / "optimizer.pt")
    torch.save(scheduler, tmp / "scheduler.pt")
    (tmp / STATE_FILE).write_text(json.dumps(state, indent=2) + "\n", encoding="utf-8")


def publish(run_dir: Path, step: int, keep: int) -> Path:
    """Rename the staged checkpoint into place and drop all but the newest ``keep``."""
    final = checkpoint_dir(run_dir, step)
    shutil.rmtree(final, ignore_errors=True)
    staging(run_dir, step).rename(final)
    done = sorted(p for p in (run_dir / CHECKPOINTS_DIR).glob("step-*") if not p.name.endswith(".tmp"))
    for old in done[:-keep]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def load(path: Path, rank: int) -> dict[str, Any]:
    """Everything a checkpoint holds for process ``rank``."""
    def read(name: str) -> Any:
        return load_file(path / name)

    rng = path / f"rng-rank{rank}.pt"
    return {
        "state": json.loads((path / STATE_FILE).read_text(encoding="utf-8")),
        "trainable": read("trainable.pt"),
        "optimizer": read("optimizer.pt"),
        "scheduler": read("scheduler.pt"),
        "rng": read(rng.name) if rng.exists() else None,
    }


def load_file(path: Path) -> Any:
    """One checkpoint file, read without running any code from it (see the module docstring)."""
    try:
        with torch.serialization.safe_globals(list(ALLOWED_GLOBALS)):
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        reason = str(exc).split("WeightsUnpickler error:")[-1].strip().splitlines()[0]
        raise UserError(
            f"refusing to load '{path}': it holds objects a training checkpoint never holds ({reason})",
            hint="resume only from checkpoints that step-train wrote; start the run again without --resume",
        ) from exc
