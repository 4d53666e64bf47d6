"""Resumable checkpoints: what step-train writes loads back exactly, and a crafted file is refused
without running its code."""

from __future__ import annotations

import pathlib
import random

import numpy as np
import pytest
import torch

from step_framework.errors import UserError
from step_plugins.learning import train_checkpoint as ckpt


class TouchOnLoad:
    """Unpickling this object creates a file: the code a hostile checkpoint could run."""

    def __init__(self, marker: pathlib.Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (pathlib.Path.touch, (self.marker,))


def _write(folder: pathlib.Path) -> dict:
    model = torch.nn.Linear(3, 2)
    optimizer = torch.optim.AdamW(model.parameters())
    model(torch.ones(1, 3)).sum().backward()
    optimizer.step()
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda step: 0.5)
    folder.mkdir(parents=True)
    random.seed(3), np.random.seed(3), torch.manual_seed(3)
    ckpt.save_rank_state(folder, 0)
    trainable = {k: v.detach().clone() for k, v in model.state_dict().items()}
    ckpt.save_main_state(folder, trainable, optimizer.state_dict(), scheduler.state_dict(), {"step": 1})
    return {"trainable": trainable, "optimizer": optimizer.state_dict()}


def test_a_checkpoint_loads_back_with_its_rng_state(tmp_path):
    written = _write(tmp_path / "step-000001")
    expected = (random.random(), np.random.random(), torch.rand(1))
    loaded = ckpt.load(tmp_path / "step-000001", rank=0)
    assert loaded["state"] == {"step": 1}
    assert all(torch.equal(loaded["trainable"][k], v) for k, v in written["trainable"].items())
    assert torch.equal(loaded["optimizer"]["state"][0]["exp_avg"], written["optimizer"]["state"][0]["exp_avg"])
    ckpt.set_rng_state(loaded["rng"])
    assert (random.random(), np.random.random(), torch.rand(1)) == expected


@pytest.mark.parametrize("victim", ["optimizer.pt", "scheduler.pt", "rng-rank0.pt", "trainable.pt"])
def test_a_crafted_file_is_refused_and_its_code_never_runs(tmp_path, victim):
    folder = tmp_path / "step-000001"
    _write(folder)
    marker = tmp_path / "ran"
    torch.save({"state": TouchOnLoad(marker)}, folder / victim)
    with pytest.raises(UserError) as caught:
        ckpt.load(folder, rank=0)
    assert not marker.exists()
    assert str(folder / victim) in caught.value.message and "--resume" in caught.value.hint
    torch.load(folder / victim, weights_only=False)  # the same file, loaded the unsafe way, does run code
    assert marker.exists()
