"""Several STEP-lite networks deciding as one (``planner.params.ensemble``).

An imitation policy's mistakes compound: one wrong step puts it in a state its labels never
showed. Networks trained apart make partly different mistakes, so the product of their
distributions (the mean of their log-probabilities) is surer where they agree and less sure where
one of them errs. :class:`Ensemble` gives the planner that combination under the names a single
:class:`~step_plugins.lite.model.StepLite` gives its outputs, so every decoding rule (masks,
``avoid_failed``, ``avoid_repeats``) works on it unchanged.

Every member must read the same inputs and give the same outputs: the same config, the category
vocabulary included, since one encoding of the planner input feeds them all; only the sizes
(``width``, ``hidden``) may differ.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from .model import LiteConfig, StepLite

#: Outputs that are one categorical distribution per row (the last dimension); they are combined
#: as the mean of their log-probabilities. ``where`` is one per target row and grid cell.
CATEGORICAL: frozenset[str] = frozenset({"kind", "markers", "container", "destination", "sector", "where"})
#: Config fields members may differ in: the sizes of their layers, not what they read or give.
SIZES: frozenset[str] = frozenset({"width", "hidden"})
#: Outputs that are independent yes/no logits (``known``: target known, target in view); they
#: are combined as the mean of their logits.
BINARY: frozenset[str] = frozenset({"known"})


def log_probabilities(logits: torch.Tensor) -> torch.Tensor:
    """``log_softmax`` over the last dimension; a row whose every entry is ruled out (-inf)
    stays ruled out instead of becoming NaN."""
    out = torch.log_softmax(logits, dim=-1)
    return torch.where(torch.isinf(logits).all(dim=-1, keepdim=True), logits, out)


class Ensemble(nn.Module):
    """Members that read the same input; outputs combined per :data:`CATEGORICAL` and :data:`BINARY`."""

    def __init__(self, members: Sequence[StepLite]) -> None:
        super().__init__()
        if not members:
            raise ValueError("an ensemble needs at least one member")
        for index, member in enumerate(members[1:], start=1):
            if fields := different_fields(members[0].config, member.config):
                raise DifferentNetworks(index, fields)
        self.members = nn.ModuleList(members)
        self.config: LiteConfig = members[0].config

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        outputs = [member(batch) for member in self.members]
        combined: dict[str, torch.Tensor] = {}
        for name in outputs[0]:
            stacked = torch.stack([out[name] for out in outputs])
            if name in CATEGORICAL:
                combined[name] = log_probabilities(stacked).mean(dim=0)
            elif name in BINARY:
                combined[name] = stacked.mean(dim=0)
            else:
                raise KeyError(f"no rule to combine the output {name!r}")
        return combined


class DifferentNetworks(ValueError):
    """Member ``index`` (counted from 0, the first member) is another network than the first:
    it differs in the config ``fields``."""

    def __init__(self, index: int, fields: list[str]) -> None:
        super().__init__(f"ensemble member {index} is another network than member 0: it differs in {', '.join(fields)}")
        self.index, self.fields = index, fields


def different_fields(first: LiteConfig, other: LiteConfig) -> list[str]:
    """The config fields, other than the :data:`SIZES`, in which ``other`` differs from ``first``."""
    return [name for name in vars(first) if name not in SIZES and getattr(other, name) != getattr(first, name)]
