"""Weight-decay parameter groups: one rule for every trainer."""

from __future__ import annotations

import torch
from torch import nn

from step_framework.param_groups import weight_decay_groups


def _model() -> nn.Module:
    model = nn.Sequential(nn.Linear(3, 4), nn.LayerNorm(4), nn.Linear(4, 2))
    model[2].bias.requires_grad_(False)
    return model


def test_exempt_parameters_take_no_decay_and_frozen_ones_are_left_out():
    model = _model()
    groups = weight_decay_groups(model.named_parameters(), 0.1, exempt=lambda name, p: p.ndim < 2)
    assert [g["weight_decay"] for g in groups] == [0.1, 0.0]
    assert groups[0]["params"] == [model[0].weight, model[2].weight]
    assert groups[1]["params"] == [model[0].bias, model[1].weight, model[1].bias]


def test_without_an_exemption_every_trained_parameter_decays_as_adamw_alone_would():
    torch.manual_seed(0)
    a, b = _model(), _model()
    b.load_state_dict(a.state_dict())
    groups = weight_decay_groups(b.named_parameters(), 0.1)
    assert len(groups) == 1 and groups[0]["weight_decay"] == 0.1
    trained = [p for p in a.parameters() if p.requires_grad]
    for model, optimiser in ((a, torch.optim.AdamW(trained, lr=0.1, weight_decay=0.1)),
                             (b, torch.optim.AdamW(groups, lr=0.1))):
        for _ in range(3):
            optimiser.zero_grad()
            model(torch.ones(2, 3)).square().sum().backward()
            optimiser.step()
    assert all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters()))
