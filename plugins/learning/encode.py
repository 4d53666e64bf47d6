"""Model inputs from chats: canonical samples for training (:func:`encode_sample`, :func:`collate`)
and planner prompts for a STEP checkpoint (:func:`encode_chat`).

One layout for both: the checkpoint's chat template renders the text (a STEP checkpoint's template
places the boundary tokens and puts the map before the view, eq. 6), each ``<|image_pad|>`` /
``<|map_pad|>`` placeholder is widened to the number of merged patches of its image, and the text
is tokenised segment by segment so that the assistant turns are known exactly:

* prompt segments (system, user, ``<|im_start|>assistant\\n``) get label -100;
* an assistant turn's content and its ``<|im_end|>`` are the labels (the chain of thought and the
  answer); the newline after ``<|im_end|>`` is not.

Tokenising the prompt and the answer apart is what ``generate()`` sees as well: the prompt ends
with ``<|im_start|>assistant\\n`` and the model writes the answer's tokens after it.

Images: with a STEP config the map (a sample image whose role, :meth:`Sample.roles`, is ``map``
or ``north_map``) goes to ``map_pixel_values``/``map_grid_thw`` and the view (``view``) to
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

from .model import MAP_TOKEN, is_step_config

IGNORE_INDEX = -100
VIEW, MAP = "image", "map"
#: The stream each role of a sample image (:data:`~step_plugins.data.records.IMAGE_ROLES`) takes.
IMAGE_KINDS = {records.VIEW: VIEW, records.MAP: MAP, records.NORTH_MAP: MAP}
END_OF_TURN = "<|im_end|>"


def image_kinds(sample: Sample) -> list[str]:
    """``image`` (the view) or ``map`` for each of a sample's images, from the roles it records."""
    return [IMAGE_KINDS[role] for role in sample.roles()]


def _image_tokens(processor: Any) -> tuple[str, int]:
    return processor.image_token, processor.image_processor.merge_size ** 2


def _process(processor: Any, images: list[Image.Image], images_kwargs: dict[str, Any]) -> dict[str, torch.Tensor]:
    if not images:
        return {}
    return dict(processor.image_processor(images=images, return_tensors="pt", **images_kwargs))


def _segments(processor: Any, messages: list[dict[str, Any]], add_generation_prompt: bool) -> list[tuple[str, bool]]:
    """The rendered chat as (text, is_label) segments."""
    template = processor.apply_chat_template
    segments: list[tuple[str, bool]] = []
    done = ""
    for k, message in enumerate(messages):
        if message["role"] != "assistant":
            continue
        prompt = template(messages[:k], tokenize=False, add_generation_prompt=True)
        full = template(messages[: k + 1], tokenize=False, add_generation_prompt=False)
        if not (prompt.startswith(done) and full.startswith(prompt)):
            raise ValueError("the chat template does not render turns one after another; cannot find the assistant span")
        answer = full[len(prompt):]
        end = answer.rfind(END_OF_TURN)
        if end < 0:
            raise ValueError(f"the chat template does not end an assistant turn with {END_OF_TURN}")
        end += len(END_OF_TURN)
        segments += [(prompt[len(done):], False), (answer[:end], True), (answer[end:], False)]
        done = full
    rest = template(messages, tokenize=False, add_generation_prompt=add_generation_prompt)
    if not rest.startswith(done):
        raise ValueError("the chat template does not render turns one after another")
    segments.append((rest[len(done):], False))
    return [(text, label) for text, label in segments if text]


def _widen(text: str, token: str, counts: list[int]) -> tuple[str, list[int]]:
    """``text`` with its first ``token`` placeholders widened to the next ``counts``."""
    pieces = text.split(token)
    if len(pieces) - 1 > len(counts):
        raise ValueError(f"the chat has more {token} placeholders than images")
    out = [pieces[0]]
    for i, piece in enumerate(pieces[1:]):
        out += [token * counts[i], piece]
    return "".join(out), counts[len(pieces) - 1:]


def encode_chat(
    processor: Any,
    messages: list[dict[str, Any]],
    views: Sequence[Image.Image],
    maps: Sequence[Image.Image],
    model_config: Any,
    add_generation_prompt: bool = False,
    images_kwargs: dict[str, Any] | None = None,
) -> dict[str, torch.Tensor]:
    """Inputs (batch of one) for a chat whose image parts are ``{"type": "image"}`` (views, in
    order) and, for a STEP config, ``{"type": "map"}`` (maps, in order).

    Returns ``input_ids``, ``attention_mask``, ``labels``, ``mm_token_type_ids`` and, when
    there are images, ``pixel_values``/``image_grid_thw`` and ``map_pixel_values``/``map_grid_thw``.
    """
    step = is_step_config(model_config)
    if maps and not step:
        raise ValueError("map parts need a STEP checkpoint; a stock checkpoint takes the map as an image")
    kwargs = images_kwargs or {}
    image_token, merge = _image_tokens(processor)
    out: dict[str, torch.Tensor] = {}
    view_inputs = _process(processor, list(views), kwargs)
    map_inputs = _process(processor, list(maps), kwargs)
    view_counts = [int(g.prod()) // merge for g in view_inputs.get("image_grid_thw", [])]
    map_counts = [int(g.prod()) // merge for g in map_inputs.get("image_grid_thw", [])]
    if view_inputs:
        out["pixel_values"] = view_inputs["pixel_values"]
        out["image_grid_thw"] = view_inputs["image_grid_thw"]
    if map_inputs:
        out["map_pixel_values"] = map_inputs["pixel_values"]
        out["map_grid_thw"] = map_inputs["image_grid_thw"]

    tokenizer = processor.tokenizer
    ids: list[int] = []
    labels: list[int] = []
    for text, is_label in _segments(processor, messages, add_generation_prompt):
        text, view_counts = _widen(text, image_token, view_counts)
        if step:
            text, map_counts = _widen(text, MAP_TOKEN, map_counts)
        piece = tokenizer(text, add_special_tokens=False)["input_ids"]
        ids += piece
        labels += piece if is_label else [IGNORE_INDEX] * len(piece)
    if view_counts or map_counts:
        raise ValueError("the chat has fewer image placeholders than images")
    input_ids = torch.tensor([ids], dtype=torch.long)
    types = torch.zeros_like(input_ids, dtype=torch.int32)
    types[input_ids == processor.image_token_id] = 1
    if step:
        types[input_ids == model_config.map_token_id] = 1
    out.update(
        input_ids=input_ids,
        attention_mask=torch.ones_like(input_ids),
        labels=torch.tensor([labels], dtype=torch.long),
        mm_token_type_ids=types,
    )
    return out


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
