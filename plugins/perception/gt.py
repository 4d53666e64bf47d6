"""The oracle segmenter (the paper's "Oracle Seg."): labels from the simulator's instance ids.

Per frame it builds two lookup tables over the observation's instance ids (id → class index,
id → traversable) and applies them with ``np.take``; no per-instance loop touches the pixels.
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Episode, Observation, Segmentation

from .params import GtParams


class GtSegmenter(StageBase):
    """Exact per-pixel categories and traversability from ``observation.instance_ids``."""

    def __init__(self, categories: tuple[str, ...], traversable: Collection[str]) -> None:
        if not categories:
            raise ValueError("the gt segmenter needs a non-empty category vocabulary")
        self.categories = tuple(categories)
        self.traversable_names = frozenset(traversable)
        self._index = {name: i for i, name in enumerate(self.categories)}
        self._known: dict[int, str] = {}  # every instance named so far this episode
        self._class_lut = np.full(1, -1, dtype=np.int32)
        self._trav_lut = np.zeros(1, dtype=bool)

    def reset(self, episode: Episode) -> None:
        self._known = {}
        self._class_lut = np.full(1, -1, dtype=np.int32)
        self._trav_lut = np.zeros(1, dtype=bool)

    def _tables(self, names: dict[int, str]) -> tuple[np.ndarray, np.ndarray]:
        """Lookup tables over every instance named so far: frames list only their own instances,
        so the tables grow (and are rebuilt) only when an instance is new or renamed."""
        if all(self._known.get(i) == name for i, name in names.items()):
            return self._class_lut, self._trav_lut
        self._known.update(names)
        size = max(self._known, default=0) + 2  # last entry catches ids above the table (clip mode)
        class_lut = np.full(size, -1, dtype=np.int32)
        trav_lut = np.zeros(size, dtype=bool)
        for instance_id, name in self._known.items():
            if instance_id <= 0:
                continue
            class_lut[instance_id] = self._index.get(name, -1)
            trav_lut[instance_id] = name in self.traversable_names
        self._class_lut, self._trav_lut = class_lut, trav_lut
        return class_lut, trav_lut

    def segment(self, observation: Observation) -> Segmentation:
        ids = observation.instance_ids
        if ids is None:
            raise ValueError(
                "the gt segmenter needs observation.instance_ids; this environment does not "
                "provide ground-truth instances (use a learned segmenter such as grounded_sam)"
            )
        class_lut, trav_lut = self._tables(observation.instance_categories)
        class_ids = np.take(class_lut, ids, mode="clip")
        traversable = np.take(trav_lut, ids, mode="clip")
        held = ids == observation.held_object_id if observation.held_object_id is not None else None
        return Segmentation(class_ids, self.categories, traversable, instance_ids=ids, held=held)


def resolve_categories(explicit: tuple[str, ...], context: BuildContext, stage: str) -> tuple[str, ...]:
    """``explicit`` if given, else the environment's vocabulary; a clear error if neither."""
    if explicit:
        return tuple(explicit)
    vocabulary = context.vocabulary()
    if vocabulary is None:
        raise UserError(f"{stage}: no category vocabulary", hint="set params.categories, or name an environment")
    return vocabulary.categories


def build(params: GtParams, context: BuildContext) -> GtSegmenter:
    vocabulary = context.vocabulary()
    traversable = params.traversable or (vocabulary.traversable if vocabulary else ())
    return GtSegmenter(resolve_categories(params.categories, context, "segmenter 'gt'"), traversable)
