"""Canonical STEP-CoT samples as model inputs for a stock Qwen2.5-VL checkpoint.

:func:`encode_sample` renders a sample's turns with the checkpoint's own chat template and
processor, exactly as the ``qwen_vl`` planner renders a prompt at inference (images as
``<|vision_start|><|image_pad|><|vision_end|>`` parts, expanded by the processor), and labels
only the assistant turns: the chain of thought, the answer and the end-of-turn token
(``<|im_end|>``). Everything else is ``-100``. :func:`collate` right-pads a list of them into a
batch. The STEP model's encoder (``step_plugins.learning.encode``) has the same two functions;
:func:`step_plugins.learning.trainer.encoder_for` picks one by the checkpoint's ``model_type``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from PIL import Image

from step_plugins.data.records import IMAGE_TAG, Sample, strip_image_tags

IGNORE = -100
END_OF_TURN = "<|im_end|>"


def chat_messages(sample: Sample) -> list[dict[str, Any]]:
    """The sample's turns as chat-template messages (user images as image parts)."""
    messages: list[dict[str, Any]] = []
    for turn in sample.messages:
        if turn["role"] == "user":
            text, n = strip_image_tags(turn["content"])
            if IMAGE_TAG in text:
                raise ValueError(f"sample {sample.id}: <image> tags must lead the user turn")
            parts: list[dict[str, Any]] = [{"type": "image"}] * n
            messages.append({"role": "user", "content": [*parts, {"type": "text", "text": text}]})
        else:
            messages.append({"role": turn["role"], "content": turn["content"]})
    return messages


def _chunks(messages: list[dict[str, Any]], processor: Any, end: str) -> list[tuple[str, bool]]:
    """The rendered conversation as (text, supervised) pieces, in order."""
    render = processor.apply_chat_template
    chunks: list[tuple[str, bool]] = []
    done = ""
    for i, message in enumerate(messages):
        if message["role"] != "assistant":
            continue
        prompt = render(messages[:i], tokenize=False, add_generation_prompt=True)
        full = render(messages[: i + 1], tokenize=False)
        if not (prompt.startswith(done) and full.startswith(prompt)):
            raise ValueError("the chat template does not render turns as prefixes of each other")
        reply = full[len(prompt):]
        cut = reply.find(end)
        cut = len(reply) if cut < 0 else cut + len(end)
        chunks += [(prompt[len(done):], False), (reply[:cut], True), (reply[cut:], False)]
        done = full
    if not chunks:
        raise ValueError("a training sample needs an assistant turn")
    return [(text, supervised) for text, supervised in chunks if text]


def load_images(sample: Sample, dataset_dir: Path) -> list[Image.Image]:
    images = []
    for ref in sample.images:
        with Image.open(Path(dataset_dir) / ref) as image:
            images.append(image.convert("RGB"))
    return images


def encode_sample(sample: Sample, dataset_dir: Path, processor: Any, model_config: Any) -> dict[str, torch.Tensor]:
    """``input_ids``, ``attention_mask``, ``labels`` (1-D) and, with images, ``pixel_values``
    and ``image_grid_thw`` of one sample. ``model_config`` is unused by the stock encoder."""
    del model_config
    tokenizer = processor.tokenizer
    end = END_OF_TURN if END_OF_TURN in tokenizer.get_vocab() else tokenizer.eos_token
    chunks = _chunks(chat_messages(sample), processor, end)
    images = load_images(sample, dataset_dir)
    head, head_supervised = chunks[0]
    if head_supervised:
        raise ValueError(f"sample {sample.id}: the conversation starts with an assistant turn")
    kwargs: dict[str, Any] = {"text": [head], "return_tensors": "pt"}
    if images:
        kwargs["images"] = images
    first = processor(**kwargs)
    ids = [first["input_ids"][0]]
    labels = [torch.full_like(ids[0], IGNORE)]
    for text, supervised in chunks[1:]:
        piece = torch.tensor(tokenizer(text, add_special_tokens=False)["input_ids"], dtype=torch.long)
        ids.append(piece)
        labels.append(piece.clone() if supervised else torch.full_like(piece, IGNORE))
    input_ids = torch.cat(ids)
    out = {
        "input_ids": input_ids,
        "attention_mask": torch.ones_like(input_ids),
        "labels": torch.cat(labels),
    }
    if images:
        out["pixel_values"] = first["pixel_values"]
        out["image_grid_thw"] = first["image_grid_thw"]
    return out


def collate(encoded: list[dict[str, torch.Tensor]], pad_token_id: int = 0) -> dict[str, torch.Tensor]:
    """Right-pad samples into one batch (ids with ``pad_token_id``, mask 0, labels -100);
    image patches and grids are concatenated in sample order."""
    length = max(int(e["input_ids"].shape[0]) for e in encoded)

    def pad(key: str, value: int) -> torch.Tensor:
        rows = [torch.nn.functional.pad(e[key], (0, length - e[key].shape[0]), value=value) for e in encoded]
        return torch.stack(rows)

    batch = {"input_ids": pad("input_ids", pad_token_id), "attention_mask": pad("attention_mask", 0),
             "labels": pad("labels", IGNORE)}
    with_images = [e for e in encoded if "pixel_values" in e]
    if with_images:
        batch["pixel_values"] = torch.cat([e["pixel_values"] for e in with_images])
        batch["image_grid_thw"] = torch.cat([e["image_grid_thw"] for e in with_images])
    return batch
