"""STEP-lite: a small two-stream planner that points at markers.

The layout follows STEP's at a small scale. A view encoder and a map encoder (the Annotated
Semantic Map with the subgoal's labels as heat channels) make feature maps; the subgoal,
what is held and the recent decisions are embedded as tokens. A kind head picks one of
:data:`~step_plugins.lite.features.CHOICES`; a pointer head scores every marker from the view
features at its pixel, the map features where it lies on the map, and its geometry. Its
auxiliary heads state what a chain of thought states (is the target known, in the view, in
which sector), and a direction head answers Stream B's direction questions from the map alone.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from .features import (
    CHOICES,
    GLOBAL_FEATURES,
    HISTORY,
    HISTORY_TOKENS,
    MARKER,
    MARKER_FEATURES,
    SUBGOAL_ACTIONS,
)


@dataclass
class LiteConfig:
    """Architecture and input switches (saved with the weights).

    ``use_map``/``use_markers`` are the ablation switches: without the map its inputs are
    zeroed, without markers the pointer head is never asked."""

    categories: list[str] = field(default_factory=list)
    width: int = 32
    hidden: int = 128
    use_map: bool = True
    use_markers: bool = True

    def to_dict(self) -> dict:
        return asdict(self)


def _conv(cin: int, cout: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


def _coords(x: torch.Tensor) -> torch.Tensor:
    """x with two channels of normalised (u, v) coordinates appended."""
    b, _, h, w = x.shape
    v = torch.linspace(-1, 1, h, device=x.device).view(1, 1, h, 1).expand(b, 1, h, w)
    u = torch.linspace(-1, 1, w, device=x.device).view(1, 1, 1, w).expand(b, 1, h, w)
    return torch.cat([x, u, v], dim=1)


class _Encoder(nn.Module):
    """A small CNN: [B, C, H, W] -> features [B, width, H/4, W/4] and a pooled vector."""

    def __init__(self, cin: int, width: int) -> None:
        super().__init__()
        self.body = nn.Sequential(_conv(cin + 2, width // 2, 2), _conv(width // 2, width, 2), _conv(width, width, 1))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.body(_coords(x))
        return f, torch.cat([f.mean(dim=(2, 3)), f.amax(dim=(2, 3))], dim=1)


def _sample(features: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
    """Features at normalised points uv [B, M, 2] (bilinear): [B, M, C]."""
    out = F.grid_sample(features, uv.unsqueeze(2), mode="bilinear", padding_mode="border", align_corners=True)
    return out.squeeze(3).transpose(1, 2)


class StepLite(nn.Module):
    """The STEP-lite planner network (see the module docstring)."""

    def __init__(self, config: LiteConfig) -> None:
        super().__init__()
        self.config = config
        w, h = config.width, config.hidden
        self.view = _Encoder(3, w)
        self.map = _Encoder(5, w)
        self.action = nn.Embedding(len(SUBGOAL_ACTIONS), 16)
        self.category = nn.Embedding(len(config.categories) + 1, 16)
        self.holding = nn.Embedding(2, 8)
        self.history = nn.Embedding(len(HISTORY_TOKENS), 8)
        tokens = 16 + 16 + 16 + 8 + 8 * HISTORY
        self.trunk = nn.Sequential(nn.Linear(4 * w + tokens + GLOBAL_FEATURES, h), nn.ReLU(inplace=True),
                                   nn.Linear(h, h), nn.ReLU(inplace=True))
        self.kind = nn.Linear(h, len(CHOICES))
        self.marker_in = nn.Linear(2 * w + MARKER_FEATURES, h)
        self.marker_context = nn.Linear(h, h)  # the decision context, added to every marker's features
        self.pointer = nn.Sequential(nn.ReLU(inplace=True), nn.Linear(h, h), nn.ReLU(inplace=True), nn.Linear(h, 1))
        self.known = nn.Linear(h, 2)  # chain-of-thought heads: target known, target in view
        self.sector = nn.Linear(h, 8)
        self.direction = nn.Sequential(nn.Linear(2 * w, h), nn.ReLU(inplace=True), nn.Linear(h, 8))

    @staticmethod
    def _images(batch: dict[str, torch.Tensor], use_map: bool) -> tuple[torch.Tensor, torch.Tensor]:
        view = batch["view"].float() / 255.0
        world = torch.cat([batch["map_rgb"].float() / 255.0, batch["heat"].float()], dim=1)
        if not use_map:
            world = torch.zeros_like(world)
        return view, world

    def forward(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Logits: ``kind`` [B, 8], ``markers`` [B, M] (-inf where none), ``known`` [B, 2],
        ``sector`` [B, 8]."""
        cfg = self.config
        view, world = self._images(batch, cfg.use_map)
        fv, pv = self.view(view)
        fm, pm = self.map(world)
        t = batch["tokens"]
        text = torch.cat([self.action(t[:, 0]), self.category(t[:, 1]), self.category(t[:, 2]), self.holding(t[:, 3]),
                          self.history(batch["history"]).flatten(1)], dim=1)
        geometry = batch["geometry"].float() * (1.0 if cfg.use_map else 0.0)
        g = self.trunk(torch.cat([pv, pm, text, geometry], dim=1))
        kind = self.kind(g)
        markers = batch["markers"].float()
        valid = batch["marker_ids"] >= 0
        if not cfg.use_map:
            markers = torch.cat([markers[..., :2], torch.zeros_like(markers[..., 2:])], dim=-1)
        feats = torch.cat([_sample(fv, markers[..., 0:2]), _sample(fm, markers[..., 2:4]), markers], dim=-1)
        hidden = self.marker_in(feats) + self.marker_context(g).unsqueeze(1)
        scores = self.pointer(hidden).squeeze(-1).masked_fill(~valid, float("-inf"))
        no_marker = ~valid.any(dim=1)
        if not cfg.use_markers:
            no_marker = torch.ones_like(no_marker)
        kind = kind.masked_fill(no_marker.unsqueeze(1) & (torch.arange(len(CHOICES), device=kind.device) == MARKER), float("-inf"))
        return {"kind": kind, "markers": scores, "known": self.known(g), "sector": self.sector(g)}

    def direction_logits(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Stream B: the sector [B, 8] of the category drawn in ``heat``'s first channel."""
        _, world = self._images(batch, True)
        _, pm = self.map(world)
        return self.direction(pm)
