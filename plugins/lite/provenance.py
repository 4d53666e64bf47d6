"""What a STEP-lite training run depends on, as fingerprints saved with its weights and metrics.

The first shipped weights recorded only the recipe name, the seed, the dataset's path and the
best epoch; their run folder said the code was a commit *with uncommitted changes*. So a
retrain could not tell whether it saw the same data, the same code or the same threads. A run
now records:

* ``arrays``: the SHA-256 of the encoded arrays each part trains or evaluates on (inputs and
  labels, :data:`~.dataset.ARRAY_FIELDS` and :data:`~.dataset.LABEL_FIELDS`; ``container`` only
  where a row has a container label), so the data *as the
  network sees it* (the samples, their images and the encoding code together) is pinned;
* ``code``: the SHA-256 of the source files that shape training (this package, the pointing
  and the shared optimiser helpers), whether or not they are committed (the run folder's
  provenance.json has the git state);
* ``threads``, ``torch``, ``numpy``, ``device`` and the CPU's name: floating-point sums depend on them.

metrics.json keeps them (``provenance``); the weights file does not, so that weights trained as
before these fingerprints existed are still written byte for byte as before.
"""

from __future__ import annotations

import hashlib
import platform
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .dataset import ARRAY_FIELDS, LABEL_FIELDS, LATER_INPUTS, LiteArrays

_PACKAGE = Path(__file__).resolve().parent
#: The sources a training run's result depends on (besides the data).
CODE_FILES: tuple[Path, ...] = (
    *sorted(_PACKAGE.glob("*.py")),
    _PACKAGE.parent / "vlm" / "pointing.py",
    _PACKAGE.parents[1] / "step_framework" / "param_groups.py",
    _PACKAGE.parents[1] / "step_framework" / "seeding.py",
)


def arrays_sha256(arrays: LiteArrays, read: Collection[str] = ()) -> str:
    """SHA-256 of a part's encoded inputs and labels (names, dtypes, shapes and bytes); of the
    :data:`~.dataset.LATER_INPUTS` only those in ``read`` (the ones the network reads), so a run
    without them keeps the fingerprint it had before they existed."""
    digest = hashlib.sha256()
    # without a container label the (all -1) container column adds nothing: arrays built for a
    # model without the containers part keep the fingerprint they had before it existed
    labels = [k for k in LABEL_FIELDS if k != "container" or (arrays.container >= 0).any()]
    inputs = [k for k in ARRAY_FIELDS if k not in LATER_INPUTS or k in read]
    fields = [(f"input_{k}", arrays.inputs[k]) for k in inputs] + [(k, getattr(arrays, k)) for k in labels]
    for name, value in fields:
        value = np.ascontiguousarray(value)
        digest.update(f"{name}:{value.dtype.str}:{value.shape};".encode())
        digest.update(value.tobytes())
    return digest.hexdigest()


def code_sha256() -> str:
    """SHA-256 over :data:`CODE_FILES` (their paths relative to the repository, and contents)."""
    digest = hashlib.sha256()
    root = _PACKAGE.parents[1]
    for path in CODE_FILES:
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def fingerprints(train: LiteArrays, held: LiteArrays, read: Collection[str] = ()) -> dict[str, Any]:
    """What the data (as encoded) and the code were: the part of :func:`run_provenance` that
    depends on the inputs only (``read``: see :func:`arrays_sha256`)."""
    return {"arrays": {"train": arrays_sha256(train, read), "heldout": arrays_sha256(held, read)},
            "code": code_sha256()}


def run_provenance(pinned: dict[str, Any], device: torch.device) -> dict[str, Any]:
    """``pinned`` (:func:`fingerprints`) and the machine's side (see the module docstring)."""
    return {
        **pinned,
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "device": str(device),
        "cpu": _cpu(),
    }
