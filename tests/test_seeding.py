"""One seeding function for episodes and trainers: Python, NumPy and (when loaded) torch."""

from __future__ import annotations

import random

import numpy as np
import torch

from step_framework.seeding import seed_everything


def _draws() -> tuple[float, float, float]:
    return random.random(), float(np.random.random()), float(torch.rand(()))


def test_the_same_seed_gives_the_same_draws_and_another_seed_others():
    seed_everything(7)
    first = _draws()
    seed_everything(7)
    assert _draws() == first
    seed_everything(8)
    assert all(a != b for a, b in zip(_draws(), first))


def test_seeds_beyond_numpys_range_are_folded_into_it():
    seed_everything(2**32 + 5)
    big = float(np.random.random())
    seed_everything(5)
    assert float(np.random.random()) == big
