"""A segmenter wrapper that injects seeded, documented errors (the "segmentation failure" mode).

Errors, applied in this order to the wrapped segmenter's output (object = any category that is
not traversable and not ``Wall``/``Door``):

1. **missed instances** (``miss_instance_rate``): an object instance's pixels become -1;
2. **class confusion** (``confusion_rate``): an instance gets another object category of the
   vocabulary (drawn uniformly, never its own);
3. **boundaries** (``boundary_px``, ``boundary_rate``): masks of the chosen instances are eroded
   (their pixels within ``|boundary_px|`` of another label become -1) or dilated (pixels of
   non-objects within ``boundary_px`` take the neighbouring object's class, the larger class
   index where two compete);
4. **missed floor**: with probability ``missed_floor_rate`` a frame loses its whole traversable
   mask, and ``floor_patch_rate`` drops square floor patches; lost floor pixels become -1.

Per-instance draws come from a hash of (seed, episode seed, frame, instance id, error kind) —
with ``persistence: episode`` the frame is left out so an instance stays missed all episode.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

import cv2
import numpy as np

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Episode, Observation, Segmentation

from .params import NoisyParams

_MISS, _CONFUSE, _CONFUSE_TO, _BOUNDARY, _FLOOR, _PATCH = range(6)


def hashed_uniform(keys: np.ndarray, *salt: int) -> np.ndarray:
    """Deterministic uniform numbers in [0, 1) for integer ``keys`` (splitmix64 of key and salt)."""
    x = np.asarray(keys, dtype=np.uint64).copy()
    with np.errstate(over="ignore"):
        for s in salt:
            x ^= np.uint64(s & 0xFFFFFFFFFFFFFFFF) + np.uint64(0x9E3779B97F4A7C15) + (x << np.uint64(6))
            x += np.uint64(0x9E3779B97F4A7C15)
            x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
            x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
            x ^= x >> np.uint64(31)
    return (x >> np.uint64(11)).astype(np.float64) / float(1 << 53)


class NoisySegmenter(StageBase):
    """Wraps ``base`` and corrupts its segmentation as :class:`NoisyParams` describes."""

    def __init__(self, base: Any, params: NoisyParams, seed: int, structural: Collection[str] = ()) -> None:
        """``structural`` categories (floor, walls) are never confused with objects."""
        self.base = base
        self.structural = frozenset(structural)
        self.params = params
        self.seed = int(seed)
        self._episode_seed = 0
        self._frame = 0

    def reset(self, episode: Episode) -> None:
        if hasattr(self.base, "reset"):
            self.base.reset(episode)
        self._episode_seed = int(episode.seed)
        self._frame = 0

    def close(self) -> None:
        if hasattr(self.base, "close"):
            self.base.close()

    def _draw(self, keys: np.ndarray, kind: int) -> np.ndarray:
        frame = self._frame if self.params.persistence == "frame" else 0
        return hashed_uniform(keys, self.seed, self._episode_seed, frame, kind)

    def segment(self, observation: Observation) -> Segmentation:
        seg = self.base.segment(observation)
        p = self.params
        class_ids = seg.class_ids.copy()
        traversable = seg.traversable.copy()
        categories = seg.categories
        object_classes = np.array([i for i, c in enumerate(categories) if c not in self.structural], dtype=np.int32)
        is_object_class = np.zeros(len(categories) + 1, dtype=bool)  # index -1 → last entry, False
        is_object_class[object_classes] = True
        instances = seg.instance_ids if seg.instance_ids is not None else class_ids + 1
        objects = is_object_class[class_ids]
        touched = np.unique(instances[objects]) if objects.any() else np.zeros(0, dtype=np.int64)
        touched = touched[touched > 0]

        if touched.size and (p.miss_instance_rate > 0 or p.confusion_rate > 0 or p.boundary_px):
            size = int(touched.max()) + 1
            keep_lut = np.ones(size, dtype=bool)
            keep_lut[touched] = self._draw(touched, _MISS) >= p.miss_instance_rate
            confuse_lut = np.zeros(size, dtype=bool)
            if p.confusion_rate > 0 and object_classes.size > 1:
                confuse_lut[touched] = self._draw(touched, _CONFUSE) < p.confusion_rate
            flat_inst = instances.ravel()
            inst_objects = objects.ravel() & (flat_inst > 0) & (flat_inst < size)
            idx = np.flatnonzero(inst_objects)
            ids_here = flat_inst[idx]
            flat_class = class_ids.reshape(-1)
            missed = ~keep_lut[ids_here]
            flat_class[idx[missed]] = -1
            if confuse_lut.any():
                conf_ids = np.flatnonzero(confuse_lut)
                # shift by 1..n-1 within the object classes, so the new class is never the old one
                shift = 1 + (self._draw(conf_ids, _CONFUSE_TO) * (object_classes.size - 1)).astype(np.int64)
                new_class = np.full(size, -1, dtype=np.int64)
                new_class[conf_ids] = shift
                sel = confuse_lut[ids_here] & ~missed
                old = flat_class[idx[sel]]
                pos = np.searchsorted(object_classes, old)
                flat_class[idx[sel]] = object_classes[(pos + new_class[ids_here[sel]]) % object_classes.size]
            if p.boundary_px:
                chosen = np.zeros(size, dtype=bool)
                chosen[touched] = self._draw(touched, _BOUNDARY) < p.boundary_rate
                mask = np.zeros(flat_class.shape, dtype=bool)
                mask[idx] = chosen[ids_here] & (flat_class[idx] >= 0)
                chosen_px = mask.reshape(class_ids.shape)
                protected = is_object_class[class_ids] & ~chosen_px
                grown = self._boundary(class_ids, chosen_px, protected, p.boundary_px)
                traversable &= ~grown

        if p.missed_floor_rate > 0 and self._draw(np.array([0]), _FLOOR)[0] < p.missed_floor_rate:
            class_ids[traversable] = -1
            traversable[:] = False
        elif p.floor_patch_rate > 0 and traversable.any():
            h, w = traversable.shape
            ph, pw = -(-h // p.patch_px), -(-w // p.patch_px)
            patches = np.arange(ph * pw, dtype=np.int64)
            drop = (self._draw(patches, _PATCH) < p.floor_patch_rate).reshape(ph, pw)
            drop_px = np.repeat(np.repeat(drop, p.patch_px, 0), p.patch_px, 1)[:h, :w] & traversable
            class_ids[drop_px] = -1
            traversable[drop_px] = False
        self._frame += 1
        return Segmentation(class_ids, categories, traversable, seg.instance_ids, seg.scores, seg.held)

    @staticmethod
    def _boundary(class_ids: np.ndarray, chosen: np.ndarray, protected: np.ndarray, px: int) -> np.ndarray:
        """Erode (px < 0) or dilate (px > 0) the ``chosen`` pixels' labels in place; dilation
        never overwrites ``protected`` pixels. Returns the pixels that dilation relabelled."""
        r = abs(px)
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        if px < 0:
            labels = class_ids.astype(np.float32)
            # a chosen pixel is a boundary pixel if its neighbourhood holds any other label
            lo = cv2.erode(labels, kernel, borderType=cv2.BORDER_REPLICATE)
            hi = cv2.dilate(labels, kernel, borderType=cv2.BORDER_REPLICATE)
            class_ids[chosen & ((lo != labels) | (hi != labels))] = -1
            return np.zeros(class_ids.shape, dtype=bool)
        else:
            source = np.where(chosen, class_ids, -1).astype(np.float32)
            grown = cv2.dilate(source, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=-1.0)
            free = ~chosen & ~protected & (grown >= 0)
            class_ids[free] = grown[free].astype(np.int32)
            return free


def build(params: NoisyParams, context: BuildContext) -> NoisySegmenter:
    if context.registry is None:
        raise UserError("segmenter 'noisy' must be built by the runner (it builds its base from the registry)")
    spec = context.registry.get("segmenter", params.base, where="segmenter 'noisy' base: ")
    base = spec.build(spec.params.model_validate(params.base_params), context)
    seed = context.seed if params.seed is None else params.seed
    vocabulary = context.vocabulary()
    return NoisySegmenter(base, params, seed, vocabulary.structural if vocabulary else ())
