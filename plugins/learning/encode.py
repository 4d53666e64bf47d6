"""Canonical samples as training inputs (:func:`encode_sample`) and batches of them (:func:`collate`).

The chat encoding itself is the STEP model's (:func:`step_plugins.step_model.chat.encode_chat`),
the same one the ``qwen_vl`` planner uses for its prompts, so training and inference see the same
tokens. Images: with a STEP config the map (a sample image whose role, :meth:`Sample.roles`, is
``map`` or ``north_map``) goes to ``map_pixel_values``/``map_grid_thw`` and the view (``view``) to
``pixel_values``/``image_grid_thw``; with a stock config every image is an ordinary image, in
``<image>`` tag order, as the stock ``qwen_vl`` planner sends them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from PIL import Image

from step_plugins.data import records
from step_plugins.data.records import Sample, strip_image_tags
from step_plugins.step_model.chat import IGNORE_INDEX, MAP, VIEW, encode_chat
from step_plugins.step_model.model import is_step_config

#: The stream each role of a sample image (:data:`~step_plugins.data.records.IMAGE_ROLES`) takes.
IMAGE_KINDS = {records.VIEW: VIEW, records.MAP: MAP, records.NORTH_MAP: MAP}


def image_kinds(sample: Sample) -> list[str]:
    """``image`` (the view) or ``map`` for each of a sample's images, from the roles it records."""
    return [IMAGE_KINDS[role] for role in sample.roles()]


def sample_chat(sample: Sample | dict[str, Any], step: bool) -> tuple[list[dict[str, Any]], list[str], list[str]]:
    """(messages with image parts, view paths, map paths) of a canonical sample."""
    if isinstance(sample, dict):
        sample = Sample.from_dict(sample)
    kinds = image_kinds(sample) if step else [VIEW] * len(sample.images)
    messages: list[dict[str, Any]] = []
    for message in sample.messages:
        content = message["content"]
        if message["role"] != "user":
            messages.append({"role": message["role"], "content": content})
            continue
        text, n = strip_image_tags(content)
        if n != len(sample.images):
            raise ValueError(f"sample {sample.id}: {n} <image> tags for {len(sample.images)} images")
        parts: list[dict[str, Any]] = [{"type": kind} for kind in kinds]
        messages.append({"role": "user", "content": [*parts, {"type": "text", "text": text}]})
    views = [p for p, k in zip(sample.images, kinds) if k == VIEW]
    maps = [p for p, k in zip(sample.images, kinds) if k == MAP]
    return messages, views, maps


def _open(dataset_dir: Path, path: str) -> Image.Image:
    with Image.open(Path(dataset_dir) / path) as image:
        return image.convert("RGB")


def encode_sample(sample: Sample | dict[str, Any], dataset_dir: str | Path, processor: Any, model_config: Any,
                  images_kwargs: dict[str, Any] | None = None) -> dict[str, torch.Tensor]:
    """One canonical sample (:class:`~step_plugins.data.records.Sample`) as training inputs.

    ``input_ids``, ``attention_mask``, ``labels`` (-100 except on the assistant turn: its text and
    ``<|im_end|>``), ``mm_token_type_ids``, and the images: ``pixel_values``/``image_grid_thw`` for
    views and, with a STEP ``model_config``, ``map_pixel_values``/``map_grid_thw`` for maps. Every
    tensor has a leading batch dimension of one (images: all patches of the sample's images).
    """
    messages, views, maps = sample_chat(sample, is_step_config(model_config))
    return encode_chat(
        processor, messages, [_open(Path(dataset_dir), p) for p in views], [_open(Path(dataset_dir), p) for p in maps],
        model_config, images_kwargs=images_kwargs,
    )


#: Keys whose tensors are patches (concatenated along dim 0) rather than padded token rows.
IMAGE_KEYS = ("pixel_values", "image_grid_thw", "map_pixel_values", "map_grid_thw")
PAD_VALUES = {"labels": IGNORE_INDEX, "attention_mask": 0, "mm_token_type_ids": 0}


def collate(items: Sequence[dict[str, torch.Tensor]], pad_token_id: int = 0) -> dict[str, torch.Tensor]:
    """A batch of :func:`encode_sample` outputs: token rows padded on the right (``input_ids`` with
    ``pad_token_id``, ``labels`` with -100, masks with 0), image patches and grids concatenated in
    sample order."""
    if not items:
        raise ValueError("collate needs at least one sample")
    batch: dict[str, torch.Tensor] = {}
    length = max(int(item["input_ids"].shape[-1]) for item in items)
    for key in items[0]:
        if key in IMAGE_KEYS:
            continue
        rows = []
        for item in items:
            row = item[key].reshape(-1)
            pad = row.new_full((length - row.shape[0],), PAD_VALUES.get(key, pad_token_id))
            rows.append(torch.cat([row, pad]))
        batch[key] = torch.stack(rows)
    for key in IMAGE_KEYS:
        present = [item[key] for item in items if key in item]
        if present:
            batch[key] = torch.cat(present, dim=0)
    return batch
