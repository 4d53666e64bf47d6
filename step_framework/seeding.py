"""One way to seed the global random number generators, for episodes and for trainers."""

from __future__ import annotations

import random
import sys

import numpy as np


def seed_everything(seed: int) -> None:
    """Seed Python's and NumPy's global generators, and torch's (CPU and CUDA) if torch is loaded.

    Torch is not imported here: a run whose stages never load it stays free of it."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.manual_seed(seed)
