"""Optimiser parameter groups: which trainable parameters weight decay applies to."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

#: ``exempt(name, parameter)``: True when weight decay must not apply to the parameter.
Exemption = Callable[[str, Any], bool]


def weight_decay_groups(named_parameters: Iterable[tuple[str, Any]], weight_decay: float,
                        exempt: Exemption | None = None) -> list[dict[str, Any]]:
    """AdamW-style groups of the parameters that train (``requires_grad``), in model order:
    those that decay with ``weight_decay``, then the ``exempt`` ones with 0; empty groups are left
    out. Without ``exempt`` every trained parameter decays."""
    trained = [(name, p, exempt is not None and exempt(name, p)) for name, p in named_parameters if p.requires_grad]
    decay = [p for _, p, free in trained if not free]
    rest = [p for _, p, free in trained if free]
    groups = [{"params": decay, "weight_decay": weight_decay}, {"params": rest, "weight_decay": 0.0}]
    return [g for g in groups if g["params"]]
