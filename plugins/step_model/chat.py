"""Chats as STEP-model inputs: one encoding for the planner's prompts and the trainer's samples.

The checkpoint's chat template renders the text (a STEP checkpoint's template places the boundary
tokens and puts the map before the view, eq. 6), each ``<|image_pad|>`` / ``<|map_pad|>``
placeholder is widened to the number of merged patches of its image, and the text is tokenised
segment by segment so that the assistant turns are known exactly:

* prompt segments (system, user, ``<|im_start|>assistant\\n``) get label :data:`IGNORE_INDEX`;
* an assistant turn's content and its ``<|im_end|>`` are the labels (the chain of thought and the
  answer); the newline after ``<|im_end|>`` is not.

Tokenising the prompt and the answer apart is what ``generate()`` sees as well: the prompt ends
with ``<|im_start|>assistant\\n`` and the model writes the answer's tokens after it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from PIL import Image

from .model import MAP_TOKEN, is_step_config

#: The label of a token that is not trained on (torch's cross-entropy ``ignore_index``).
IGNORE_INDEX = -100
#: The image part types of a chat: a view (``{"type": "image"}``) and a map (``{"type": "map"}``).
VIEW, MAP = "image", "map"
END_OF_TURN = "<|im_end|>"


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
