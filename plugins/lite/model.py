"""STEP-lite: a small two-stream planner that points at markers.

The layout follows STEP's at a small scale. A view encoder and a map encoder (the Annotated
Semantic Map with the subgoal's labels as heat channels) make feature maps; the subgoal,
what is held and the recent decisions are embedded as tokens. A kind head picks one of
:data:`~step_plugins.lite.features.CHOICES`; a pointer head scores every marker from the view
features at its pixel, the map features where it lies on the map, and its geometry. Its
auxiliary heads state what a chain of thought states (is the target known, in the view, in
which sector), and a direction head answers Stream B's direction questions from the map alone.

Optional parts (off in a config that does not name them, so older weights load and run
exactly as before):

* ``where``: a where-to-look head. It reads the map features and the map's labels (each one's
  category embedded at its cell) and gives, for the subgoal's target and receptacle, a
  distribution over :data:`~step_plugins.lite.where.GRID` x GRID map cells. Each marker is
  scored with the where-to-look value at its place on the map and the share of it that lies in
  the marker's direction (:func:`where_at_markers`).
* ``failure_inputs``: the last decision's failure code and how each recent decision went.
* ``cot_condition``: the chain-of-thought facts (target known, in view, its sector, where to
  look) are predicted first and fed into the decision heads. Training feeds the true facts
  (teacher forcing, ``facts=`` of :meth:`StepLite.forward`); inference feeds the model's own.
* ``plan_position``: how many subgoals follow the current one
  (:data:`~step_plugins.lite.features.PLAN_POSITIONS`). A navigation that ends the episode
  (ObjectNav) must stop closer to its object than one that an interaction follows.
* ``subgoal_age``: how many decisions were taken for the current subgoal before this one
  (:data:`~step_plugins.lite.features.AGE_BUCKETS`). The search teacher opens containers once
  exploring has not found the object; without this input a fresh search and a long one look alike.
* ``search_age``: while the subgoal's object is not known (in the view or on the map), how many
  of the subgoal's decisions were taken without knowing it; nothing once it is known, so that
  the network cannot time its stops by it (``subgoal_age`` let it copy the privileged expert's
  short approaches: docs/step-lite.md).
* ``mapped``: which categories the map labels (a multi-hot over the vocabulary, from the map's
  labels), read by the trunk and, with ``navigate``, by the destination head as a per-category
  bias. From the pooled map features alone the kind head cannot tell whether a usual place of
  the object is on the map, which decides whether walking there is a choice at all.
* ``memory``: the categories walked to and opened for the current subgoal before this decision
  (:class:`~step_plugins.lite.features.SubgoalMemory`), read by the trunk and, with ``navigate``,
  by the destination head as a per-category bias. The search teacher walks to the usual places
  and containers it has not yet checked; without it a checked fridge and a fresh one look alike.
* ``tilt``: how far the camera is tilted from the pitch the episode began with, in looks
  (:func:`~step_plugins.lite.features.camera_tilt`, from the history and its outcomes). The view
  alone hardly tells a camera looking at the ceiling from one looking ahead, and the teacher levels
  the camera before it walks on.
* ``sight``: what the view shows by depth (:func:`~step_plugins.lite.features.sight_features`,
  measured as :mod:`step_plugins.data.sight` does): whether the target and the receptacle are in
  view, in reach, how far, where in the image, and the free floor ahead. The view's pixels carry
  no depth, and the teacher interacts only within reach and steps only onto free floor.
* ``visits``: how many earlier decisions of the episode were taken near each marker and near
  the agent (:mod:`step_plugins.data.visits`), so that a search need not walk in circles.
* ``containers``: two more choices, ``open`` and ``close`` (:data:`~step_plugins.lite.features.CHOICES`),
  and a container head over the category vocabulary that says which category to open or close
  (the planner keeps to the categories in view). The search teacher opens containers while the
  subgoal's object is not found, and closes them after.
* ``navigate`` (with ``containers``): one more choice, ``navigate``, and a destination head over
  the category vocabulary: the local planner walks to the nearest instance of that category on
  the map (the planner keeps to the categories the map shows). The heuristic's strongest search
  move (a walk to a usual place of the object), outside the paper's action space (Eq. 8).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from .features import (
    AGE_BUCKETS,
    FAILURES,
    GLOBAL_FEATURES,
    HISTORY,
    HISTORY_TOKENS,
    MARKER,
    MARKER_FEATURES,
    OUTCOMES,
    PLAN_POSITIONS,
    SIGHT_FEATURES,
    SUBGOAL_ACTIONS,
    TILT_RANGE,
    Categories,
    choice_count,
)
from .where import CELL, GRID

#: Length of the fact vector the decision reads with ``cot_condition``: known, in view, the
#: sector (8), and per where-to-look channel its expected (x, y) and its peak.
FACTS: int = 2 + 8 + 2 * 3
#: Width of the ``sight`` part's encoding of :data:`~step_plugins.lite.features.SIGHT_FEATURES`.
SIGHT_TOKENS: int = 32
#: Config fields added after the first shipped weights, with the values that give the old model.
OPTIONAL_PARTS: dict[str, bool] = {"where": False, "failure_inputs": False, "cot_condition": False, "plan_position": False,
                                   "visits": False, "containers": False, "navigate": False, "subgoal_age": False,
                                   "search_age": False, "mapped": False, "memory": False, "tilt": False,
                                   "sight": False}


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
    where: bool = False
    failure_inputs: bool = False
    cot_condition: bool = False
    plan_position: bool = False
    visits: bool = False
    containers: bool = False
    navigate: bool = False
    subgoal_age: bool = False
    search_age: bool = False
    mapped: bool = False
    memory: bool = False
    tilt: bool = False
    sight: bool = False

    def __post_init__(self) -> None:
        if self.navigate and not self.containers:
            raise ValueError("the navigate part needs the containers part (its choice follows open and close)")

    def to_dict(self) -> dict:
        """The saved form; the optional parts are left out while off, so a model without them
        writes the same header as before they existed."""
        return {k: v for k, v in asdict(self).items() if not (k in OPTIONAL_PARTS and v == OPTIONAL_PARTS[k])}

    @property
    def extended(self) -> bool:
        """Whether any optional part is on."""
        return any(getattr(self, k) != v for k, v in OPTIONAL_PARTS.items())

    @property
    def choices(self) -> int:
        """How many :data:`~step_plugins.lite.features.CHOICES` the kind head scores."""
        return choice_count(self.containers, self.navigate)


def _conv(cin: int, cout: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


@functools.lru_cache(maxsize=16)
def _coord_planes(h: int, w: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """The (u, v) planes of :func:`_coords`, [1, 1, h, w] each (made once per size and device)."""
    v = torch.linspace(-1, 1, h, device=device).view(1, 1, h, 1).expand(1, 1, h, w)
    u = torch.linspace(-1, 1, w, device=device).view(1, 1, 1, w).expand(1, 1, h, w)
    return u, v


def _coords(x: torch.Tensor) -> torch.Tensor:
    """x with two channels of normalised (u, v) coordinates appended."""
    b, _, h, w = x.shape
    u, v = _coord_planes(h, w, x.device)
    return torch.cat([x, u.expand(b, 1, h, w), v.expand(b, 1, h, w)], dim=1)


class LastCall:
    """A module's last inputs and outputs, given again for equal inputs (``torch.equal``): an
    eval-mode network is a function of its inputs, so the outputs are the ones it would compute.
    Off unless :meth:`StepLite.reuse_unchanged` turns it on (the planner, deciding step by step
    on a map that often stays the same); never in training."""

    def __init__(self) -> None:
        self.inputs: tuple[torch.Tensor, ...] | None = None
        self.outputs: object = None

    def __call__(self, module: nn.Module, *inputs: torch.Tensor) -> object:
        last = self.inputs
        if last is not None and len(last) == len(inputs) and all(map(torch.equal, last, inputs)):
            return self.outputs
        self.inputs, self.outputs = inputs, module(*inputs)
        return self.outputs


def _through(memo: LastCall | None, module: nn.Module, *inputs: torch.Tensor):
    """``module(*inputs)``, through ``memo`` when one is given and the module is in eval mode."""
    if memo is None or module.training or torch.is_grad_enabled():
        return module(*inputs)
    return memo(module, *inputs)


class _Encoder(nn.Module):
    """A small CNN: [B, C, H, W] -> features [B, width, H/4, W/4] and a pooled vector."""

    def __init__(self, cin: int, width: int) -> None:
        super().__init__()
        self.body = nn.Sequential(_conv(cin + 2, width // 2, 2), _conv(width // 2, width, 2), _conv(width, width, 1))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.body(_coords(x))
        return f, torch.cat([f.mean(dim=(2, 3)), f.amax(dim=(2, 3))], dim=1)


class _WhereHead(nn.Module):
    """Where to look: map features plus the labels' category embeddings at their cells, queried
    by a category embedding -> logits over GRID x GRID cells."""

    def __init__(self, width: int, n_categories: int, query: int) -> None:
        super().__init__()
        e = 16
        self.label = nn.Embedding(n_categories + 1, e)
        self.body = nn.Sequential(nn.Conv2d(width + e, width, 3, 1, 1), nn.ReLU(inplace=True))
        self.film = nn.Linear(query, width)
        self.out = nn.Conv2d(width, 1, 1)
        self.affinity = nn.Linear(query, e, bias=False)  # how much the query's objects sit at each label
        self.memo: LastCall | None = None  # the body's last call (StepLite.reuse_unchanged)

    def label_grid(self, cats: torch.Tensor, uv: torch.Tensor) -> torch.Tensor:
        """[B, E, GRID, GRID]: the embeddings of the labels in each cell, summed."""
        b, n = cats.shape
        valid = cats >= 0
        xy = torch.clamp(torch.floor(uv / CELL), 0, GRID - 1).long()
        cell = (xy[..., 1] * GRID + xy[..., 0]).masked_fill(~valid, 0)
        emb = self.label(cats.clamp(min=0)) * valid.unsqueeze(-1).float()
        grid = torch.zeros(b, GRID * GRID, emb.shape[-1], device=emb.device, dtype=emb.dtype)
        grid = grid.scatter_add(1, cell.unsqueeze(-1).expand(-1, -1, emb.shape[-1]), emb)
        return grid.transpose(1, 2).reshape(b, -1, GRID, GRID)

    def forward(self, fm: torch.Tensor, labels: torch.Tensor, queries: list[torch.Tensor]) -> torch.Tensor:
        """Logits [B, len(queries), GRID * GRID]."""
        h = _through(self.memo, self.body, torch.cat([fm, labels], dim=1))
        out = []
        for q in queries:
            z = F.relu(h + self.film(q)[..., None, None])
            affinity = (labels * self.affinity(q)[..., None, None]).sum(dim=1)
            out.append((self.out(z).squeeze(1) + affinity).flatten(1))
        return torch.stack(out, dim=1)


def where_summary(probs: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
    """Per channel of where-to-look distributions [B, 2, GRID * GRID]: the expected (x, y) in
    [-1, 1] and the peak probability times the number of cells (1: flat), zeros where the channel
    has no category (``present`` [B, 2]). [B, 6]."""
    axis = (torch.arange(GRID, device=probs.device, dtype=probs.dtype) + 0.5) / GRID * 2 - 1
    grid = probs.view(*probs.shape[:2], GRID, GRID)
    ex = (grid.sum(dim=2) * axis).sum(dim=-1)
    ey = (grid.sum(dim=3) * axis).sum(dim=-1)
    peak = torch.log1p(probs.amax(dim=-1) * GRID * GRID)
    return (torch.stack([ex, ey, peak], dim=-1) * present.unsqueeze(-1).float()).flatten(1)


#: Width of the embedding of a set of categories (the ``mapped`` and ``memory`` parts).
CATEGORY_SET_TOKENS: int = 32


def mapped_categories(label_cats: torch.Tensor, n_categories: int) -> torch.Tensor:
    """[B, n_categories] float: 1 where the map shows a label of that category (``label_cats``
    [B, L], -1 where no label; index 0, an unknown category, counts like any other)."""
    valid = label_cats >= 0
    out = torch.zeros(label_cats.shape[0], n_categories, device=label_cats.device)
    out.scatter_add_(1, label_cats.clamp(min=0), valid.float())
    return out.clamp(max=1.0)


#: Where-to-look features per marker and channel: the lift at the marker's cell and the share of
#: the mass that lies in the marker's direction from the agent.
WHERE_MARKER_FEATURES: int = 2


@functools.lru_cache(maxsize=4)
def _cell_directions(device: torch.device) -> torch.Tensor:
    """Unit vectors [GRID * GRID, 2] from the map's centre to each cell's centre (x right, y down)."""
    axis = (torch.arange(GRID, device=device, dtype=torch.float32) + 0.5) / GRID * 2 - 1
    xy = torch.stack(torch.meshgrid(axis, axis, indexing="xy"), dim=-1).reshape(-1, 2)
    return xy / xy.norm(dim=-1, keepdim=True)


def where_at_markers(probs: torch.Tensor, marker_uv: torch.Tensor) -> torch.Tensor:
    """[B, M, 2 * WHERE_MARKER_FEATURES] from where-to-look distributions [B, 2, GRID * GRID] and
    the markers' normalised map positions [B, M, 2]: per channel, log(1 + p * cells) at the marker
    and the mass within the marker's direction (weighted by the squared positive cosine)."""
    lift = torch.log1p(probs * GRID * GRID).view(-1, 2, GRID, GRID)
    at = _sample(lift, marker_uv, align_corners=False)  # [B, M, 2]
    heading = marker_uv / marker_uv.norm(dim=-1, keepdim=True).clamp(min=1e-6)
    cone = torch.relu(heading @ _cell_directions(probs.device).T) ** 2  # [B, M, cells]
    toward = torch.einsum("bmc,bkc->bmk", cone, probs)  # [B, M, 2]
    return torch.cat([at, toward], dim=-1)


def _sample(features: torch.Tensor, uv: torch.Tensor, align_corners: bool = True) -> torch.Tensor:
    """Features at normalised points uv [B, M, 2] (bilinear): [B, M, C]. ``align_corners=False``
    reads -1 and 1 as the outer edges of the outer cells (the where-to-look grid's geometry)."""
    out = F.grid_sample(features, uv.unsqueeze(2), mode="bilinear", padding_mode="border", align_corners=align_corners)
    return out.squeeze(3).transpose(1, 2)


class StepLite(nn.Module):
    """The STEP-lite planner network (see the module docstring)."""

    def __init__(self, config: LiteConfig) -> None:
        super().__init__()
        self.config = config
        self._map_memo: LastCall | None = None  # the map encoder's last call (reuse_unchanged)
        w, h = config.width, config.hidden
        self.n_categories = len(Categories(config.categories))  # index 0 is the unknown category
        self.view = _Encoder(3, w)
        self.map = _Encoder(5, w)
        self.action = nn.Embedding(len(SUBGOAL_ACTIONS), 16)
        self.category = nn.Embedding(len(config.categories) + 1, 16)
        self.holding = nn.Embedding(2, 8)
        self.history = nn.Embedding(len(HISTORY_TOKENS), 8)
        tokens = 16 + 16 + 16 + 8 + 8 * HISTORY
        if config.failure_inputs:
            self.failure = nn.Embedding(len(FAILURES), 16)
            self.outcome = nn.Embedding(len(OUTCOMES), 4)
            tokens += 16 + 4 * HISTORY
        if config.plan_position:
            self.plan = nn.Embedding(PLAN_POSITIONS, 8)
            tokens += 8
        if config.visits:
            tokens += 1
        if config.subgoal_age:
            self.age = nn.Embedding(AGE_BUCKETS, 8)
            tokens += 8
        if config.search_age:
            self.search = nn.Embedding(AGE_BUCKETS, 8)
            tokens += 8
        if config.mapped:
            self.mapped_in = nn.Linear(self.n_categories, CATEGORY_SET_TOKENS)
            tokens += CATEGORY_SET_TOKENS
        if config.memory:
            self.memory_in = nn.Linear(2 * self.n_categories, CATEGORY_SET_TOKENS)
            tokens += CATEGORY_SET_TOKENS
        if config.tilt:
            self.tilt = nn.Embedding(2 * TILT_RANGE + 1, 8)
            tokens += 8
        if config.sight:
            self.sight_in = nn.Sequential(nn.Linear(SIGHT_FEATURES, SIGHT_TOKENS), nn.ReLU(inplace=True))
            tokens += SIGHT_TOKENS
        self.trunk = nn.Sequential(nn.Linear(4 * w + tokens + GLOBAL_FEATURES, h), nn.ReLU(inplace=True),
                                   nn.Linear(h, h), nn.ReLU(inplace=True))
        self.kind = nn.Linear(h, config.choices)
        marker_features = 2 * w + MARKER_FEATURES
        if config.where:
            self.where = _WhereHead(w, len(config.categories), 16)
            marker_features += 2 * WHERE_MARKER_FEATURES
        if config.visits:
            marker_features += 1
        if config.cot_condition:
            self.facts_in = nn.Linear(FACTS, h)
        self.marker_in = nn.Linear(marker_features, h)
        self.marker_context = nn.Linear(h, h)  # the decision context, added to every marker's features
        self.pointer = nn.Sequential(nn.ReLU(inplace=True), nn.Linear(h, h), nn.ReLU(inplace=True), nn.Linear(h, 1))
        self.known = nn.Linear(h, 2)  # chain-of-thought heads: target known, target in view
        self.sector = nn.Linear(h, 8)
        self.direction = nn.Sequential(nn.Linear(2 * w, h), nn.ReLU(inplace=True), nn.Linear(h, 8))
        if config.containers:
            self.container = nn.Linear(h, self.n_categories)
        if config.navigate:
            self.destination = nn.Linear(h, self.n_categories)
            if config.mapped:
                self.destination_mapped = nn.Parameter(torch.zeros(1))  # the bias of a category on the map
            if config.memory:
                self.destination_walked = nn.Parameter(torch.zeros(1))  # the bias of one walked to before

    def reuse_unchanged(self, on: bool = True) -> None:
        """In eval mode without gradients, give the map encoder's and the where head's body's last
        outputs again when their inputs are equal to the last call's (:class:`LastCall`): a
        planner deciding on an unchanged map skips them, with the same numbers."""
        self._map_memo = LastCall() if on else None
        if self.config.where:
            self.where.memo = LastCall() if on else None

    @staticmethod
    def _images(batch: dict[str, torch.Tensor], use_map: bool) -> tuple[torch.Tensor, torch.Tensor]:
        view = batch["view"].float() / 255.0
        world = torch.cat([batch["map_rgb"].float() / 255.0, batch["heat"].float()], dim=1)
        if not use_map:
            world = torch.zeros_like(world)
        return view, world

    def forward(self, batch: dict[str, torch.Tensor], facts: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
        """Logits: ``kind`` [B, config.choices], ``markers`` [B, M] (-inf where none), ``known`` [B, 2],
        ``sector`` [B, 8]; with ``where`` also ``where`` [B, 2, GRID * GRID]; with ``containers``
        also ``container`` [B, categories + 1] (index 0: unknown); with ``navigate`` also
        ``destination`` [B, categories + 1].

        ``facts`` (training with ``cot_condition``): the true facts the decision reads instead of
        the model's own, per row where ``facts["forced"]`` is true: ``known`` [B, 2] (0/1),
        ``sector`` [B] (-1 when unknown), ``where`` [B, 2, GRID * GRID] (distributions) and
        ``where_have`` [B, 2]."""
        cfg = self.config
        view, world = self._images(batch, cfg.use_map)
        fv, pv = self.view(view)
        fm, pm = _through(self._map_memo, self.map, world)
        t = batch["tokens"]
        parts = [self.action(t[:, 0]), self.category(t[:, 1]), self.category(t[:, 2]), self.holding(t[:, 3]),
                 self.history(batch["history"]).flatten(1)]
        if cfg.failure_inputs:
            parts += [self.failure(batch["failure"][:, 0]), self.outcome(batch["outcomes"]).flatten(1)]
        if cfg.plan_position:
            parts.append(self.plan(batch["plan"][:, 0]))
        if cfg.visits:
            parts.append(batch["visits_here"].float())
        if cfg.subgoal_age:
            parts.append(self.age(batch["age"][:, 0]))
        if cfg.search_age:
            parts.append(self.search(batch["unknown_for"][:, 0]))
        on_map = None
        if cfg.mapped:
            on_map = mapped_categories(batch["label_cats"], self.n_categories)
            if not cfg.use_map:
                on_map = torch.zeros_like(on_map)
            parts.append(self.mapped_in(on_map))
        if cfg.memory:
            parts.append(self.memory_in(batch["subgoal_memory"].float().flatten(1)))
        if cfg.tilt:
            parts.append(self.tilt(batch["tilt"][:, 0]))
        if cfg.sight:
            parts.append(self.sight_in(batch["sight"].float()))
        text = torch.cat(parts, dim=1)
        geometry = batch["geometry"].float() * (1.0 if cfg.use_map else 0.0)
        g = self.trunk(torch.cat([pv, pm, text, geometry], dim=1))
        result: dict[str, torch.Tensor] = {}
        if cfg.cot_condition:  # the facts come first; without it the heads run last, as they always did
            result.update(known=self.known(g), sector=self.sector(g))
        where_probs = None
        if cfg.where:
            labels = self.where.label_grid(batch["label_cats"], batch["label_uv"].float())
            if not cfg.use_map:
                labels = torch.zeros_like(labels)
            result["where"] = self.where(fm, labels, [self.category(t[:, 1]), self.category(t[:, 2])])
            present = t[:, 1:3] > 0
            where_probs = torch.softmax(result["where"], dim=-1) * present.unsqueeze(-1).float()
        if cfg.cot_condition:
            known = torch.sigmoid(result["known"])
            sector = torch.softmax(result["sector"], dim=-1) * known[:, :1]
            own = [known, sector]
            if where_probs is not None:
                own.append(where_summary(where_probs, t[:, 1:3] > 0))
            own_facts = torch.cat(own, dim=1)
            if facts is not None:
                forced, true_probs = self._true_facts(facts, where_probs)
                pick = facts["forced"].unsqueeze(-1)
                own_facts = torch.where(pick, forced, own_facts)
                if where_probs is not None:
                    where_probs = torch.where(pick.unsqueeze(-1), true_probs, where_probs)
            g = g + self.facts_in(F.pad(own_facts, (0, FACTS - own_facts.shape[1])))
        kind = self.kind(g)
        if cfg.containers:
            result["container"] = self.container(g)
        if cfg.navigate:
            result["destination"] = self.destination(g)
            if on_map is not None:
                result["destination"] = result["destination"] + self.destination_mapped * on_map
            if cfg.memory:
                walked = batch["subgoal_memory"][:, 0].float()
                result["destination"] = result["destination"] + self.destination_walked * walked
        markers = batch["markers"].float()
        valid = batch["marker_ids"] >= 0
        if not cfg.use_map:
            markers = torch.cat([markers[..., :2], torch.zeros_like(markers[..., 2:])], dim=-1)
        sampled = [_sample(fv, markers[..., 0:2]), _sample(fm, markers[..., 2:4]), markers]
        if where_probs is not None:
            sampled.append(where_at_markers(where_probs, markers[..., 2:4]))
        if cfg.visits:
            sampled.append(batch["visits"].float().unsqueeze(-1))
        feats = torch.cat(sampled, dim=-1)
        hidden = self.marker_in(feats) + self.marker_context(g).unsqueeze(1)
        scores = self.pointer(hidden).squeeze(-1).masked_fill(~valid, float("-inf"))
        no_marker = ~valid.any(dim=1)
        if not cfg.use_markers:
            no_marker = torch.ones_like(no_marker)
        kind = kind.masked_fill(no_marker.unsqueeze(1) & (torch.arange(cfg.choices, device=kind.device) == MARKER), float("-inf"))
        if not cfg.cot_condition:
            # the order in which the graph is built sets the order in which gradients add up:
            # kept as it was, so weights without the new parts train bit for bit as before
            result.update(known=self.known(g), sector=self.sector(g))
        return {"kind": kind, "markers": scores, "known": result["known"], "sector": result["sector"],
                **{k: v for k, v in result.items() if k not in ("known", "sector")}}

    @staticmethod
    def _true_facts(facts: dict[str, torch.Tensor], where_probs: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The fact vector (and where-to-look distributions) the decision reads when forced."""
        known = facts["known"].float()
        sector = F.one_hot(facts["sector"].clamp(min=0), 8).float() * (facts["sector"] >= 0).unsqueeze(-1).float()
        parts = [known, sector]
        true_probs = None
        if where_probs is not None:
            have = facts["where_have"]
            true_probs = facts["where"].float() * have.unsqueeze(-1).float()
            parts.append(where_summary(true_probs, have))
        return torch.cat(parts, dim=1), true_probs

    def direction_logits(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Stream B: the sector [B, 8] of the category drawn in ``heat``'s first channel."""
        _, world = self._images(batch, True)
        _, pm = self.map(world)
        return self.direction(pm)
