"""STEP-lite training arrays from a STEP-CoT dataset folder (``step-data``'s output).

Stream A samples give the decision labels and, from ``meta.facts``, the chain-of-thought
targets; Stream B direction samples give map-only direction questions about any labelled
category, answered from their keyframe's map. :func:`build` encodes a part of a dataset once
and caches the arrays in ``<dataset>/cache/`` (keyed by the shards' sizes and this encoding's
version), so ablation runs share the work.

The where-to-look targets come from ``meta.where`` (the true instance positions the data engine
stores; :mod:`.where`), the failure inputs from ``meta.failure`` and ``meta.history_outcomes``
(absent: nothing failed), the plan position from ``meta.subgoals_left`` (absent: from the
episode's breakdown sample), the visit counts from ``meta.visits`` (absent: replayed from the
trajectory's samples, :func:`replayed_visits`). A dataset made before those fields trains
everything else. How many decisions were taken for the subgoal before each sample (the
``subgoal_age`` input), and how many while its object was not known (``search_age``), are
replayed from the trajectory's samples too (:func:`subgoal_decisions`, :func:`search_decisions`),
and so are the categories walked to and opened for the subgoal before each sample (the
``memory`` input, :func:`subgoal_memories`, from what was done at each earlier sample).

For a model with the ``containers`` part (``build(..., containers=True)``), the search teacher's
openings and closings of containers that are not the subgoal's own interaction
(:func:`container_label`) become the choices ``open`` / ``close`` with the container's category
(``container``); without it they are dropped as ``foreign_interaction``, as every other
interaction that is not the subgoal's own is. With the ``navigate`` part too
(``build(..., navigate=True)``), a ``navigate <category>`` label (a search teacher run with
``navigate: true``) becomes the choice ``navigate`` with that category in the same column;
without it such a label is dropped as ``kind_navigate``. With ``walk_to_mapped`` as well, the
expert's marker or base-action label of a state whose target is on the map, out of view and
beyond reach (:func:`mapped_walk`) becomes a walk to the target's category: the heuristic's own
move there, which no round labels (the expert walks to the instance marker by marker).

With ``labels="base"`` (the no-marker ablation) a marker label is replaced by the base action
the expert takes at that step: ``meta.expert_action`` in an on-policy round's samples, else
read from the pose of the keyframe that follows.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from PIL import Image

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import SUBGOAL_INTERACTIONS, Subgoal
from step_framework.vocabulary import Vocabulary
from step_plugins.data.keyframe import SECTORS
from step_plugins.data.records import MAP, STREAM_A_TYPE, VIEW, Sample, read_manifest, read_samples, shard_paths
from step_plugins.data.sight import Sight
from step_plugins.data.visits import Visits, count_visits
from step_plugins.vlm.pointing import PromptPoints

from .features import (
    CHOICES,
    CONTAINER_CHOICES,
    INTERACT,
    MARKER,
    NAVIGATE,
    STOP,
    Categories,
    LiteInput,
    SubgoalMemory,
    encode,
    heat,
    label_points,
    map_centre,
    model_map_scale,
    subgoal_categories,
)
from .search_rule import LOOK_AROUND_DECISIONS, SearchPlaces, search_label
from .where import GRID, target_distribution, true_cells

log = logging.getLogger(__name__)

ENCODING_VERSION = 13
ARRAY_FIELDS = ("view", "map_rgb", "heat", "markers", "marker_ids", "geometry", "tokens", "history", "label_cats",
                "label_uv", "failure", "outcomes", "plan", "visits",
                "visits_here", "age", "unknown_for", "subgoal_memory", "tilt", "sight")
#: Inputs added after weights were trained on this encoding: a run whose network does not read
#: one fingerprints its arrays without it (:func:`~.provenance.arrays_sha256`), as before it existed.
LATER_INPUTS: dict[str, str] = {"age": "subgoal_age", "unknown_for": "search_age", "subgoal_memory": "memory",
                                "tilt": "tilt", "sight": "sight"}
LABEL_FIELDS = ("kind", "marker", "known", "sector", "episode", "where", "where_have", "where_cells", "direction_row",
                "direction_heat", "direction_sector", "container")


@dataclass
class LiteArrays:
    """A part of a dataset, encoded: one row per Stream A sample, plus direction questions."""

    inputs: dict[str, np.ndarray]  # ARRAY_FIELDS, stacked
    kind: np.ndarray  # int64 [N] index into CHOICES
    marker: np.ndarray  # int64 [N] row of the labelled marker, -1 unless kind is marker
    known: np.ndarray  # int64 [N, 2]: target known, target in view
    sector: np.ndarray  # int64 [N] sector of the target when known, else -1
    episode: np.ndarray  # str [N]
    where: np.ndarray  # float16 [N, 2, GRID * GRID]: where the target / receptacle really are (target_distribution)
    where_have: np.ndarray  # bool [N, 2]: whether that channel has a target (a category with instances)
    where_cells: np.ndarray  # bool [N, 2, GRID * GRID]: the cells holding an instance (true_cells)
    direction_row: np.ndarray  # int64 [K] Stream A row whose map the question is about
    direction_heat: np.ndarray  # float16 [K, S, S] the asked category's labels
    direction_sector: np.ndarray  # int64 [K]
    dropped: dict[str, int]
    container: np.ndarray  # int64 [N] category index of the container to open / close or of the destination, else -1

    def __len__(self) -> int:
        return len(self.kind)


def categories_of(dataset: Path, containers: bool = False, navigate: bool = False) -> list[str]:
    """Every category a subgoal of ``dataset`` names (the model's category vocabulary); with
    ``containers`` also every container a label opens or closes (:func:`container_label`), with
    ``navigate`` every category a label walks to (:func:`destination_label`)."""
    names: set[str] = set()
    for sample in read_samples(dataset):
        spec = sample.meta.get("subgoal_spec") if sample.stream == "A" else None
        if spec:
            names.update(n for n in (spec.get("target"), spec.get("receptacle")) if n)
        opened = container_label(sample) if containers and sample.stream == "A" else None
        if opened is not None:
            names.add(opened[1])
        destination = destination_label(sample) if navigate and sample.stream == "A" else None
        if destination is not None:
            names.add(destination)
    return sorted(names)


def _rgb(dataset: Path, relative: str) -> np.ndarray:
    with Image.open(dataset / relative) as image:
        return np.asarray(image.convert("RGB"))


def encode_sample(dataset: Path, sample: Sample, categories: Categories, plan_lengths: dict[str, int] | None = None,
                  visits: Visits | None = None, subgoal_decisions: int | None = None,
                  search_decisions: int | None = None, memory: SubgoalMemory | None = None) -> LiteInput:
    """A Stream A sample's network input, from its saved images and ``meta`` (see features).
    ``plan_lengths`` (episode id -> number of subgoals, :func:`plan_lengths`) gives the plan
    position, and ``visits`` the visit counts, of a sample made before ``meta.subgoals_left`` and
    ``meta.visits`` were stored (``meta`` wins where it has them); ``subgoal_decisions`` the
    decisions taken for its subgoal before it (:func:`subgoal_decisions`) and ``search_decisions``
    those taken while its object was not known (:func:`search_decisions`); ``memory`` what was
    walked to and opened for it before (:func:`subgoal_memories`)."""
    points = PromptPoints.from_dict(sample.meta["points"])
    view_path, map_path = sample.image(VIEW), sample.image(MAP)
    view = None if view_path is None else _rgb(dataset, view_path)
    world = None if map_path is None else _rgb(dataset, map_path)
    spec = sample.meta.get("subgoal_spec")
    return encode(view, world, points, categories, Subgoal.from_dict(spec) if spec else None,
                  sample.meta.get("holding"), sample.history(), sample.meta.get("failure"),
                  sample.meta.get("history_outcomes"), _subgoals_left(sample, plan_lengths or {}),
                  Visits.from_dict(sample.meta["visits"]) if "visits" in sample.meta else visits, subgoal_decisions,
                  search_decisions, memory, Sight.from_dict(sample.meta["sight"]) if "sight" in sample.meta else None)


def _earlier_in_subgoal(stream_a: list[Sample], counts: Callable[[Sample], bool]) -> list[int]:
    """For each sample (sorted by episode, step and subgoal), how many earlier samples of the same
    trajectory and subgoal ``counts`` holds for."""
    out: list[int] = []
    current, count = None, 0
    for sample in stream_a:
        key = (sample.episode_id, sample.subgoal_index)
        if key != current:
            current, count = key, 0
        out.append(count)
        count += counts(sample)
    return out


def subgoal_decisions(stream_a: list[Sample]) -> list[int]:
    """For each Stream A sample (sorted by episode, step and subgoal), how many earlier samples of
    its trajectory were taken for the same subgoal: the decisions the planner made for it before
    this one (each decision of a round is a keyframe; one without a kept sample is missed, so
    the replay never counts more than the planner does)."""
    return _earlier_in_subgoal(stream_a, lambda sample: True)


def _known(sample: Sample) -> bool:
    """``meta.facts.known``: the subgoal's object was in the view or labelled on the map."""
    return bool(sample.meta.get("facts", {}).get("known"))


def search_decisions(stream_a: list[Sample]) -> list[int | None]:
    """For each Stream A sample (sorted as for :func:`subgoal_decisions`): None when its subgoal's
    object is known (:func:`_known`), else how many earlier samples of the same subgoal were
    taken while it was not known."""
    earlier = _earlier_in_subgoal(stream_a, lambda sample: not _known(sample))
    return [None if _known(sample) else count for sample, count in zip(stream_a, earlier)]


def _done_at(sample: Sample) -> dict:
    """The decision taken at a sample: ``meta.acted`` (on-policy rounds: the learner's or the
    teacher's), else its label (the expert acted)."""
    return sample.meta.get("acted") or sample.label or {}


def _previous_in_subgoal(stream_a: list[Sample]) -> list[dict | None]:
    """For each Stream A sample (sorted as for :func:`subgoal_decisions`), the decision taken at
    the sample of the same trajectory and subgoal before it (None at the first)."""
    out: list[dict | None] = []
    current, previous = None, None
    for sample in stream_a:
        key = (sample.episode_id, sample.subgoal_index)
        if key != current:
            current, previous = key, None
        out.append(previous)
        previous = _done_at(sample)
    return out


def subgoal_memories(stream_a: list[Sample]) -> list[SubgoalMemory]:
    """For each Stream A sample (sorted as for :func:`subgoal_decisions`), the categories walked to
    and opened at the earlier samples of the same trajectory and subgoal."""
    out: list[SubgoalMemory] = []
    current, memory = None, SubgoalMemory()
    for sample in stream_a:
        key = (sample.episode_id, sample.subgoal_index)
        if key != current:
            current, memory = key, SubgoalMemory()
        out.append(memory)
        memory = memory.after(_done_at(sample))
    return out


def plan_lengths(samples: list[Sample]) -> dict[str, int]:
    """Episode id -> how many subgoals its plan has, from the Stream B breakdown samples (their
    ``meta.truth.subgoals``: the episode's own decomposition, which its keyframes follow)."""
    return {s.episode_id: len(s.meta["truth"]["subgoals"]) for s in samples
            if s.stream == "B" and s.type == "breakdown" and "subgoals" in s.meta.get("truth", {})}


def window_of(dataset: Path) -> float | None:
    """The map renderer's window (m) the dataset's recipe drew its maps with (None: unknown)."""
    try:
        recipe = read_manifest(dataset).get("recipe") or {}
    except (OSError, ValueError):
        return None
    return ((recipe.get("map_renderer") or {}).get("params") or {}).get("window_m")


def dataset_vocabulary(dataset: Path, plugins: Any | None = None) -> Vocabulary:
    """The public vocabulary of the environment the dataset's recipe (in its manifest) ran on,
    built through the plugin registry (``plugins``: the loaded plugins, else loaded here)."""
    try:
        manifest = read_manifest(dataset)
    except (OSError, ValueError) as exc:
        raise UserError(f"{dataset}/manifest.json: cannot read it ({exc})",
                        hint="data.search_rule reads the environment from the manifest step-data writes") from exc
    environment = (manifest.get("recipe") or {}).get("environment") or {}
    if not environment.get("type"):
        raise UserError(f"{dataset}/manifest.json: the recipe names no environment",
                        hint="make the dataset with step-data, whose manifest keeps the recipe")
    plugins = plugins if plugins is not None else load_plugins()
    spec = plugins.stages.get("environment", environment["type"], where=f"{dataset}/manifest.json: recipe.environment.type: ")
    stage = spec.build(spec.params.model_validate(environment.get("params") or {}), BuildContext(seed=0))
    return stage.vocabulary().public()


def replayed_visits(stream_a: list[Sample], window_m: float | None) -> dict[tuple[str, int, int], Visits]:
    """Visit counts of Stream A samples made before ``meta.visits`` was stored, replayed from the
    samples themselves: the earlier decisions are the trajectory's earlier samples (by step and
    subgoal; a decision without a kept sample is missed), each marker's floor point comes back
    from its map pixel through the heading-up map's geometry (``window_m`` wide, the agent at
    ``map_agent``). ``stream_a`` is sorted by episode, step and subgoal."""
    out: dict[tuple[str, int, int], Visits] = {}
    if not window_m:
        return out
    visited: list[tuple[float, float]] = []
    episode = None
    for sample in stream_a:
        if sample.episode_id != episode:
            episode, visited = sample.episode_id, []
        x, y, heading = sample.meta["pose"]
        floor = marker_floor_points(PromptPoints.from_dict(sample.meta["points"]), (x, y, heading), window_m)
        if floor is not None:
            out[sample.keyframe()] = count_visits(floor, (x, y), visited)
        visited.append((x, y))
    return out


def marker_floor_points(points: PromptPoints, pose: tuple[float, float, float],
                        window_m: float) -> dict[int, tuple[float, float]] | None:
    """Each marker's floor point (x, y), back from its pixel on the heading-up map that is
    ``window_m`` wide with the agent (at ``pose``: x, y, heading in degrees) at ``map_agent``
    (None without a map)."""
    if points.map_size is None or points.map_agent is None:
        return None
    x, y, heading = pose
    k = min(points.map_size) / window_m
    phi = math.radians(90.0 - heading)
    c, s = math.cos(phi), math.sin(phi)  # the map's axes are a reflection of the world's: its own inverse
    au, av = points.map_agent
    return {marker_id: (x + (c * (u - au) - s * (v - av)) / k, y + (-s * (u - au) - c * (v - av)) / k)
            for marker_id, (u, v) in points.map_markers.items()}


def _subgoals_left(sample: Sample, lengths: dict[str, int]) -> int | None:
    if "subgoals_left" in sample.meta:
        return sample.meta["subgoals_left"]
    if not sample.meta.get("subgoal_spec") or sample.episode_id not in lengths:
        return None
    return max(lengths[sample.episode_id] - 1 - sample.subgoal_index, 0)


def where_of(sample: Sample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The where-to-look targets of a Stream A sample, for the subgoal's two categories
    (:func:`~.features.subgoal_categories`): distributions [2, GRID * GRID], whether each channel
    has one [2], and the cells holding an instance [2, GRID * GRID]."""
    out = np.zeros((2, GRID * GRID), dtype=np.float32)
    have = np.zeros(2, dtype=bool)
    cells = np.zeros((2, GRID * GRID), dtype=bool)
    where = sample.meta.get("where") or {}
    points = PromptPoints.from_dict(sample.meta["points"])
    spec = sample.meta.get("subgoal_spec")
    if not where or points.map_size is None or not spec:
        return out, have, cells
    s, centre = model_map_scale(points), map_centre(points)
    for channel, name in enumerate(subgoal_categories(Subgoal.from_dict(spec))):
        found = np.asarray(where.get(name or "", []), dtype=np.float64).reshape(-1, 2) * s
        if len(found):
            out[channel] = target_distribution(found, centre)
            cells[channel] = true_cells(found, centre)
            have[channel] = True
    return out, have, cells


def _own_interaction(sample: Sample) -> bool:
    """Whether the label is the subgoal's own interaction (its action; the target is the subgoal's)."""
    spec = sample.meta.get("subgoal_spec") or {}
    return SUBGOAL_INTERACTIONS.get(spec.get("action", "")) == (sample.label or {}).get("action")


def container_label(sample: Sample) -> tuple[int, str] | None:
    """(``open`` or ``close`` choice, the container's category) of a label that opens or closes a
    container other than by the subgoal's own interaction (the search teacher's moves); else None."""
    label = sample.label or {}
    choice = CONTAINER_CHOICES.get(label.get("action") or "")
    if label.get("kind") != "interaction" or choice is None or not label.get("target") or _own_interaction(sample):
        return None
    return choice, str(label["target"])


def destination_label(sample: Sample) -> str | None:
    """The category a ``navigate`` label walks to; else None."""
    label = sample.label or {}
    return str(label["target"]) if label.get("kind") == "navigate" and label.get("target") else None


#: A mapped target out of view is walked to (``walk_to_mapped``) when farther than this (m): the
#: heuristic planner's reach.
WALK_MIN_M: float = 1.5


def mapped_walk(sample: Sample) -> str | None:
    """The category of the subgoal's target when the expert labelled the state with a marker or a
    base action while the target is on the map, not in view and beyond :data:`WALK_MIN_M`; else None."""
    label, facts = sample.label or {}, sample.meta.get("facts") or {}
    if sample.meta.get("label_source", "expert") != "expert" or label.get("kind") not in ("marker", "base_action"):
        return None
    if not facts.get("on_map") or facts.get("in_view") or (facts.get("distance_m") or 0.0) <= WALK_MIN_M:
        return None
    return facts.get("target") or None


def _label_choice(sample: Sample, ids: list[int], vocabulary: Categories | None = None,
                  navigate: bool = False, walk_to_mapped: bool = False) -> tuple[int, int, int] | str:
    """(choice, marker row, category) of a Stream A label, or the reason it cannot be used. With a
    ``vocabulary`` (a model with ``containers``), a container's opening or closing is a choice;
    without one it is a ``foreign_interaction``. With ``navigate`` too, a ``navigate`` label is."""
    label = sample.label or {}
    kind = label.get("kind")
    if navigate and vocabulary is not None:
        walk = vocabulary.index(mapped_walk(sample)) if walk_to_mapped else 0
        if walk:
            return NAVIGATE, -1, walk
        if kind == "navigate":
            destination = vocabulary.index(destination_label(sample))
            return (NAVIGATE, -1, destination) if destination else "destination_not_in_vocabulary"
    if kind == "marker":
        marker_id = label.get("marker_id")
        return (MARKER, ids.index(marker_id), -1) if marker_id in ids else "marker_not_encoded"
    if kind == "base_action":
        action = label.get("action")
        return (CHOICES.index(action), -1, -1) if action in CHOICES[1:6] else "unknown_base_action"
    if kind == "interaction":
        if _own_interaction(sample):
            return INTERACT, -1, -1
        opened = container_label(sample) if vocabulary is not None else None
        if opened is None:
            return "foreign_interaction"
        category = vocabulary.index(opened[1])
        return (opened[0], -1, category) if category else "container_not_in_vocabulary"
    if kind == "stop":
        return STOP, -1, -1
    return f"kind_{kind}"


def _expert_base_action(sample: Sample, following: Sample | None) -> int | None:
    """The base action the expert takes from ``sample``'s keyframe. An on-policy sample names it
    (``meta.expert_action``; None where the explorer gave the label): whoever acted there, the
    next keyframe's pose need not be the expert's move. An expert dataset's is read from the next
    keyframe's pose."""
    if "expert_action" in sample.meta:
        action = sample.meta["expert_action"]
        return CHOICES.index(action) if action in CHOICES[1:6] else None
    if following is None or following.step != sample.step + 1:
        return None
    (x0, y0, h0), (x1, y1, h1) = sample.meta["pose"], following.meta["pose"]
    turn = (h1 - h0 + 180.0) % 360.0 - 180.0
    if turn > 45.0:
        return CHOICES.index("RotateLeft")
    if turn < -45.0:
        return CHOICES.index("RotateRight")
    if abs(x1 - x0) + abs(y1 - y0) > 0.05:
        return CHOICES.index("MoveAhead")
    return None


def _cache_key(dataset: Path, part: str, categories: list[str], labels: str, containers: bool,
               navigate: bool = False, walk_to_mapped: bool = False, search: SearchPlaces | None = None) -> str:
    stamp = [(p.name, p.stat().st_size) for p in shard_paths(dataset, part)]
    flags: list[Any] = [containers, "navigate"] if navigate else [containers]  # the keys of before without it
    flags += ["walk_to_mapped"] if walk_to_mapped else []
    flags += [["search_rule", LOOK_AROUND_DECISIONS, sorted(search.usual.items()), sorted(search.openable),
               sorted(search.pickupable)]] if search is not None else []
    text = json.dumps([ENCODING_VERSION, part, categories, labels, *flags, stamp])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def build(dataset: str | Path, part: str, categories: list[str], labels: Literal["all", "base"] = "all",
          containers: bool = False, navigate: bool = False, walk_to_mapped: bool = False,
          search: SearchPlaces | None = None) -> LiteArrays:
    """Encode ``part`` (train | heldout) of ``dataset`` (cached; see the module docstring);
    ``containers``, ``navigate``: for a model with those parts (its ``config``);
    ``walk_to_mapped`` (with ``navigate``): see the module docstring; ``search`` (with both): the
    search teacher's labels replaced by :func:`~.search_rule.search_label` over these places."""
    dataset = Path(dataset)
    if not shard_paths(dataset, part):
        raise UserError(f"{dataset}: no {part} shards under data/", hint="make the dataset with step-data first")
    key = _cache_key(dataset, part, categories, labels, containers, navigate, walk_to_mapped, search)
    cache = dataset / "cache" / f"step-lite-{part}-{key}.npz"
    if cache.exists():
        return _load(cache)
    vocabulary = Categories(categories)
    samples = list(read_samples(dataset, part))
    stream_a = [s for s in samples if s.stream == "A" and s.type == STREAM_A_TYPE]
    if stream_a and "points" not in stream_a[0].meta:
        raise UserError(f"{dataset}: Stream A samples have no meta.points (made before STEP-lite's encoding)",
                        hint="make the dataset again with this version of step-data")
    stream_a.sort(key=lambda s: (s.episode_id, s.step, s.subgoal_index))
    rows: list[LiteInput] = []
    kind, marker, container, known, sector, episode, where, where_have, where_cells = [], [], [], [], [], [], [], [], []
    dropped: Counter[str] = Counter()
    row_of: dict[tuple[str, int, int], int] = {}
    lengths = plan_lengths(samples)
    replayed: dict[tuple[str, int, int], Visits] = {}
    if any("visits" not in s.meta for s in stream_a):
        window = window_of(dataset)
        if window is None:
            log.warning("%s: samples without meta.visits and no map window in the manifest's recipe: their visit "
                        "counts are 0 (a model with model.visits learns nothing from them)", dataset)
        replayed = replayed_visits(stream_a, window)
    ages, searches, memories = subgoal_decisions(stream_a), search_decisions(stream_a), subgoal_memories(stream_a)
    previous = _previous_in_subgoal(stream_a)
    for i, sample in enumerate(stream_a):
        relabel = None if search is None else search_label(sample, memories[i], searches[i], previous[i], search,
                                                            vocabulary)
        if relabel is not None:
            dropped[f"relabelled/search_rule/{relabel['kind']}"] += 1
            sample = dataclasses.replace(sample, label=relabel)
        encoded = encode_sample(dataset, sample, vocabulary, lengths, replayed.get(sample.keyframe()), ages[i],
                                searches[i], memories[i])
        ids = [int(m) for m in encoded.marker_ids if m >= 0]
        choice = _label_choice(sample, ids, vocabulary if containers else None, navigate, walk_to_mapped)
        if isinstance(choice, str):
            dropped[choice] += 1
            continue
        if labels == "base" and choice[0] == MARKER:
            following = stream_a[i + 1] if i + 1 < len(stream_a) and stream_a[i + 1].episode_id == sample.episode_id else None
            base = _expert_base_action(sample, following)
            if base is None:
                dropped["no_expert_base_action"] += 1
                continue
            choice = (base, -1, -1)
        facts = sample.meta.get("facts", {})
        row_of[sample.keyframe()] = len(rows)
        rows.append(encoded)
        kind.append(choice[0])
        marker.append(choice[1])
        container.append(choice[2])
        known.append([int(bool(facts.get("known"))), int(bool(facts.get("in_view")))])
        sector.append(SECTORS.index(facts["sector"]) if facts.get("sector") else -1)
        episode.append(sample.episode_id)
        target, have, cells = where_of(sample)
        where.append(target.astype(np.float16))
        where_have.append(have)
        where_cells.append(cells)
    d_row, d_heat, d_sector = [], [], []
    points_of = {s.keyframe(): s.meta["points"] for s in stream_a}
    for sample in samples:
        if sample.stream != "B" or sample.type != "direction":
            continue
        key = sample.keyframe()
        truth = sample.meta.get("truth", {})
        if key not in row_of or truth.get("sector") not in SECTORS:
            dropped["direction_unmatched"] += 1
            continue
        found = label_points(PromptPoints.from_dict(points_of[key]), truth.get("category"))
        if len(found) == 0:
            dropped["direction_unlabelled"] += 1
            continue
        d_row.append(row_of[key])
        d_heat.append(heat(found).astype(np.float16))
        d_sector.append(SECTORS.index(truth["sector"]))
    if not rows:
        raise UserError(f"{dataset}: no usable Stream A samples in {part}")
    arrays = LiteArrays(
        inputs={f: _stack(rows, f) for f in ARRAY_FIELDS},
        kind=np.asarray(kind, dtype=np.int64), marker=np.asarray(marker, dtype=np.int64),
        known=np.asarray(known, dtype=np.int64), sector=np.asarray(sector, dtype=np.int64),
        episode=np.asarray(episode), where=np.stack(where), where_have=np.stack(where_have),
        where_cells=np.stack(where_cells),
        direction_row=np.asarray(d_row, dtype=np.int64),
        direction_heat=np.stack(d_heat) if d_heat else np.zeros((0, *rows[0].heat.shape[1:]), np.float16),
        direction_sector=np.asarray(d_sector, dtype=np.int64), dropped=dict(dropped),
        container=np.asarray(container, dtype=np.int64))
    _save(cache, arrays)
    log.info("encoded %d Stream A and %d direction samples of %s/%s (dropped %s; %d walks)", len(rows), len(d_row),
             dataset, part, dict(dropped) or "none", int((arrays.kind == NAVIGATE).sum()))
    return arrays


def _stack(rows: list[LiteInput], name: str) -> np.ndarray:
    stacked = np.stack([getattr(r, name) for r in rows])
    return stacked.astype(np.float16) if name == "heat" else stacked


def _save(path: Path, arrays: LiteArrays) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fields: dict[str, Any] = {f"input_{k}": v for k, v in arrays.inputs.items()}
    for name in LABEL_FIELDS:
        fields[name] = getattr(arrays, name)
    fields["dropped"] = np.asarray(json.dumps(arrays.dropped))
    partial = path.with_suffix(".partial.npz")
    np.savez(partial, **fields)
    partial.replace(path)


def _load(path: Path) -> LiteArrays:
    with np.load(path) as data:
        inputs = {k[len("input_"):]: data[k] for k in data.files if k.startswith("input_")}
        rest = {k: data[k] for k in LABEL_FIELDS}
        dropped = json.loads(str(data["dropped"]))
    return LiteArrays(inputs=inputs, dropped=dropped, **rest)
