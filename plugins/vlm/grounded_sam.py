"""The ``grounded_sam`` segmenter: the paper's Grounded-SAM pipeline through transformers.

GroundingDINO finds boxes for text prompts — the traversability prompts (``ground``,
``carpet`` by default, eq. 1) and one phrase per object category (``CounterTop`` -> ``counter
top``), split into prompts that fit the detector's text length — and SAM turns every kept box
into a mask. Masks are painted largest first so that small objects lying on larger ones keep
their pixels; the traversable mask is the union of the ground/carpet masks minus pixels any
object claims. Image processors are the Pillow-based ones (no torchvision).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from PIL import Image
from transformers import AutoModelForZeroShotObjectDetection, AutoProcessor, SamModel, SamProcessor

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Observation, Segmentation

from .params import GroundedSAMParams
from .qwen_vl import resolve_device, resolve_dtype

log = logging.getLogger(__name__)


def category_phrase(name: str) -> str:
    """The text prompt for a category name: ``CounterTop`` -> ``counter top``."""
    spaced = re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", " ", name)
    return re.sub(r"[_\s]+", " ", spaced).strip().lower()


@dataclass(frozen=True)
class Detection:
    """One kept box: pixel corners (x0, y0, x1, y1), score and the category it names."""

    box: tuple[float, float, float, float]
    score: float
    category: str
    traversable: bool


def nms(boxes: np.ndarray, scores: np.ndarray, iou: float) -> list[int]:
    """Indices kept by greedy non-maximum suppression, best score first."""
    order = list(np.argsort(-scores, kind="stable"))
    keep: list[int] = []
    areas = np.clip(boxes[:, 2] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 1], 0, None)
    while order:
        i = order.pop(0)
        keep.append(int(i))
        if not order:
            break
        rest = np.array(order)
        x0 = np.maximum(boxes[i, 0], boxes[rest, 0])
        y0 = np.maximum(boxes[i, 1], boxes[rest, 1])
        x1 = np.minimum(boxes[i, 2], boxes[rest, 2])
        y1 = np.minimum(boxes[i, 3], boxes[rest, 3])
        inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
        union = areas[i] + areas[rest] - inter
        overlap = np.where(union > 0, inter / np.maximum(union, 1e-9), 0.0)
        order = [j for j, o in zip(order, overlap) if o <= iou]
    return keep


class GroundedSAM(StageBase):
    """Open-vocabulary segmentation of each observation."""

    def __init__(self, params: GroundedSAMParams, categories: Sequence[str], traversable: Sequence[str] = ()) -> None:
        """``traversable``: walkable categories, found through ``params.traversable_prompts`` only."""
        self.params = params
        self.categories = tuple(categories)
        self.traversable_categories = frozenset(traversable) | set(params.traversable_prompts.values())
        self.device = resolve_device(params.device)
        self.dtype = resolve_dtype(params.dtype, self.device, accelerated="float16")
        try:
            self.detector_processor = AutoProcessor.from_pretrained(
                params.detector, local_files_only=params.local_files_only
            )
            self.detector = AutoModelForZeroShotObjectDetection.from_pretrained(
                params.detector, dtype=self.dtype, local_files_only=params.local_files_only
            )
            self.sam_processor = SamProcessor.from_pretrained(params.sam, local_files_only=params.local_files_only)
            self.sam = SamModel.from_pretrained(params.sam, dtype=self.dtype, local_files_only=params.local_files_only)
        except (OSError, ValueError) as exc:
            raise UserError(
                f"cannot load grounded_sam checkpoints (detector '{params.detector}', sam '{params.sam}'): {exc}",
                hint="give local folders (or hub ids available offline) in params.detector and params.sam",
            ) from exc
        self.detector.to(self.device).eval()
        self.sam.to(self.device).eval()
        self.tokenizer = self.detector_processor.tokenizer
        budget = min(params.max_prompt_tokens, int(self.detector.config.max_text_len) - 2)
        self.prompts = self._prompts(budget)
        log.info("grounded_sam: %s + %s on %s (%s), %d categories in %d prompt(s)", params.detector, params.sam,
                 self.device, self.dtype, len(self.categories), len(self.prompts))

    # -- prompts -----------------------------------------------------------------------

    def _phrases(self) -> list[tuple[str, str, bool]]:
        """(phrase, category, traversable) for every prompt phrase."""
        phrases = [(text.lower(), category, True) for text, category in self.params.traversable_prompts.items()]
        for name in self.categories:
            if name in self.traversable_categories:
                continue
            phrase = category_phrase(name)
            if phrase:
                phrases.append((phrase, name, False))
        return phrases

    def _prompts(self, budget: int) -> list[list[tuple[str, str, bool]]]:
        """Phrases grouped into prompts of at most ``budget`` tokens."""
        groups: list[list[tuple[str, str, bool]]] = [[]]
        used = 0
        for item in self._phrases():
            cost = len(self.tokenizer(item[0], add_special_tokens=False)["input_ids"]) + 1
            if groups[-1] and used + cost > budget:
                groups.append([])
                used = 0
            groups[-1].append(item)
            used += cost
        return [g for g in groups if g]

    # -- detection ---------------------------------------------------------------------

    @torch.inference_mode()
    def _detect(self, image: Image.Image, group: list[tuple[str, str, bool]]) -> list[Detection]:
        text = ". ".join(phrase for phrase, _, _ in group) + "."
        spans = []
        cursor = 0
        for phrase, _, _ in group:
            start = text.index(phrase, cursor)
            spans.append((start, start + len(phrase)))
            cursor = start + len(phrase)
        inputs = self.detector_processor(images=image, text=text, return_tensors="pt").to(self.device)
        inputs["pixel_values"] = inputs["pixel_values"].to(self.dtype)
        offsets = self.tokenizer(text, return_offsets_mapping=True)["offset_mapping"]
        outputs = self.detector(**inputs)
        length = min(len(offsets), outputs.logits.shape[-1])
        probs = outputs.logits[0, :, :length].float().sigmoid().cpu().numpy()  # queries × tokens
        token_phrase = np.full(length, -1)
        for j, (a, b) in enumerate(offsets[:length]):
            if b > a:
                for k, (s, e) in enumerate(spans):
                    if s <= a < e:
                        token_phrase[j] = k
                        break
        real = token_phrase >= 0
        if not real.any():
            return []
        per_phrase = np.stack(
            [probs[:, token_phrase == k].max(axis=1) if (token_phrase == k).any() else np.zeros(len(probs))
             for k in range(len(group))],
            axis=1,
        )
        box_scores = probs[:, real].max(axis=1)
        best = per_phrase.argmax(axis=1)
        w, h = image.size
        boxes = outputs.pred_boxes[0].float().cpu().numpy()  # cx, cy, bw, bh in [0, 1]
        found = []
        for q in range(len(probs)):
            k = int(best[q])
            if box_scores[q] <= self.params.box_threshold or per_phrase[q, k] <= self.params.text_threshold:
                continue
            cx, cy, bw, bh = boxes[q]
            box = (
                float(np.clip((cx - bw / 2) * w, 0, w)), float(np.clip((cy - bh / 2) * h, 0, h)),
                float(np.clip((cx + bw / 2) * w, 0, w)), float(np.clip((cy + bh / 2) * h, 0, h)),
            )
            if box[2] - box[0] < 1 or box[3] - box[1] < 1:
                continue
            _, category, traversable = group[k]
            found.append(Detection(box, float(box_scores[q]), category, traversable))
        return found

    def detect(self, image: Image.Image) -> list[Detection]:
        """Kept detections over every prompt, after per-category NMS and the detection cap."""
        found = [d for group in self.prompts for d in self._detect(image, group)]
        kept: list[Detection] = []
        for category in dict.fromkeys(d.category for d in found):
            same = [d for d in found if d.category == category]
            boxes = np.array([d.box for d in same], dtype=np.float64)
            scores = np.array([d.score for d in same])
            kept += [same[i] for i in nms(boxes, scores, self.params.nms_iou)]
        ground = [d for d in kept if d.traversable]
        objects = sorted((d for d in kept if not d.traversable), key=lambda d: -d.score)
        return ground + objects[: self.params.max_detections]

    @torch.inference_mode()
    def masks(self, image: Image.Image, detections: Sequence[Detection]) -> np.ndarray:
        """N×H×W boolean SAM masks, one per detection box."""
        if not detections:
            return np.zeros((0, image.size[1], image.size[0]), dtype=bool)
        inputs = self.sam_processor(
            images=image, input_boxes=[[list(d.box) for d in detections]], return_tensors="pt"
        ).to(self.device)
        inputs["pixel_values"] = inputs["pixel_values"].to(self.dtype)
        outputs = self.sam(**inputs, multimask_output=False)
        masks = self.sam_processor.post_process_masks(
            outputs.pred_masks.float().cpu(),
            inputs["original_sizes"].cpu(),
            inputs["reshaped_input_sizes"].cpu(),
            mask_threshold=self.params.mask_threshold,
        )[0]
        return masks[:, 0].numpy().astype(bool)

    # -- the stage ---------------------------------------------------------------------

    def segment(self, observation: Observation) -> Segmentation:
        image = Image.fromarray(np.ascontiguousarray(observation.rgb[..., :3], dtype=np.uint8))
        detections = self.detect(image)
        masks = self.masks(image, detections)
        h, w = observation.rgb.shape[:2]
        class_ids = np.full((h, w), -1, dtype=np.int32)
        instance_ids = np.zeros((h, w), dtype=np.int32)
        scores = np.zeros((h, w), dtype=np.float32)
        traversable = np.zeros((h, w), dtype=bool)
        index = {name: i for i, name in enumerate(self.categories)}
        claimed = np.zeros((h, w), dtype=bool)
        order = sorted(range(len(detections)), key=lambda i: (not detections[i].traversable, -masks[i].sum()))
        for instance, i in enumerate(order, start=1):
            detection, mask = detections[i], masks[i]
            if detection.traversable:
                traversable |= mask
            else:
                claimed |= mask
                instance_ids[mask] = instance
            if detection.category in index:
                class_ids[mask] = index[detection.category]
            scores[mask] = detection.score
        traversable &= ~claimed
        return Segmentation(
            class_ids=class_ids,
            categories=self.categories,
            traversable=traversable,
            instance_ids=instance_ids,
            scores=scores,
        )


def make_grounded_sam(params: GroundedSAMParams, context: BuildContext) -> GroundedSAM:
    """Factory of the ``grounded_sam`` segmenter; the vocabulary defaults to the environment's."""
    vocabulary = context.vocabulary()
    if params.categories is not None:
        categories: tuple[str, ...] = tuple(params.categories)
    elif vocabulary is not None:
        categories = vocabulary.categories
    else:
        raise UserError(
            "grounded_sam needs a category vocabulary: params.categories or an environment",
            hint="set segmenter.params.categories=[Apple, Fridge, ...]",
        )
    for name in dict.fromkeys(params.traversable_prompts.values()):
        if name not in categories:
            categories += (name,)
    return GroundedSAM(params, categories, vocabulary.traversable if vocabulary else ())
