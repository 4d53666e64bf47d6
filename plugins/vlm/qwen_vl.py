"""Qwen2.5-VL through transformers: loading a checkpoint (hub id or folder) and generating.

The checkpoint needs the usual files: ``config.json`` and weights, the tokenizer files, the
image processor's config and a chat template. Either kind loads: a stock Qwen2.5-VL checkpoint
(the map, when shown, is the turn's second image) or a STEP checkpoint (``step_dual_stream:
true`` in ``config.json``, made by ``step-model init``), whose map image (``Prompt.map_image``)
goes through the map stream of :mod:`step_plugins.step_model.model`.

Images go through the Pillow-based ``Qwen2VLImageProcessorPil`` (no torchvision);
:class:`~step_plugins.step_model.processor.ImageOnlyQwenVLProcessor` is the stock processor
without its video half, which would need torchvision.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np
import torch
from PIL import Image
from transformers import Qwen2_5_VLForConditionalGeneration

from step_framework.errors import UserError
from step_plugins.step_model.chat import encode_chat
from step_plugins.step_model.checkpoint import is_step_checkpoint
from step_plugins.step_model.model import StepQwenVLForConditionalGeneration
from step_plugins.step_model.processor import ImageOnlyQwenVLProcessor

from .chat import Completion
from .params import GenerationParams, QwenVLBackendParams
from .prompts import Prompt

log = logging.getLogger(__name__)


def resolve_device(device: str) -> str:
    """``auto`` -> ``cuda`` when available, else ``cpu``; anything else as given."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise UserError(f"device '{device}' was asked for but torch sees no CUDA device", hint="use device=cpu or auto")
    return device


def resolve_dtype(dtype: str, device: str, accelerated: str = "bfloat16") -> torch.dtype:
    """``auto`` -> ``accelerated`` on CUDA, float32 on CPU; otherwise the named dtype."""
    if dtype == "auto":
        dtype = accelerated if device.startswith("cuda") else "float32"
    return getattr(torch, dtype)


def to_pil(image: np.ndarray) -> Image.Image:
    return Image.fromarray(np.ascontiguousarray(image[..., :3], dtype=np.uint8))


def chat_messages(prompt: Prompt) -> tuple[list[dict[str, Any]], list[Image.Image]]:
    """The prompt as chat-template messages (image parts as placeholders) and its images."""
    messages: list[dict[str, Any]] = []
    images: list[Image.Image] = []
    for message in prompt.messages:
        parts = []
        for part in message["content"]:
            if part["type"] == "image":
                parts.append({"type": "image"})
                images.append(to_pil(part["image"]))
            else:
                parts.append({"type": "text", "text": part["text"]})
        messages.append({"role": message["role"], "content": parts})
    return messages, images


def step_chat_messages(prompt: Prompt) -> tuple[list[dict[str, Any]], list[Image.Image], list[Image.Image]]:
    """The prompt for a STEP checkpoint: the map's part becomes ``{"type": "map"}``; views and maps."""
    messages: list[dict[str, Any]] = []
    views: list[Image.Image] = []
    maps: list[Image.Image] = []
    for message in prompt.messages:
        parts = []
        for part in message["content"]:
            if part["type"] == "image" and prompt.map_image is not None and part["image"] is prompt.map_image:
                parts.append({"type": "map"})
                maps.append(to_pil(part["image"]))
            elif part["type"] == "image":
                parts.append({"type": "image"})
                views.append(to_pil(part["image"]))
            else:
                parts.append({"type": "text", "text": part["text"]})
        messages.append({"role": message["role"], "content": parts})
    return messages, views, maps


class QwenVLBackend:
    """A loaded Qwen2.5-VL (stock or STEP) model and processor that answer prompts."""

    def __init__(self, params: QwenVLBackendParams) -> None:
        self.params = params
        self.device = resolve_device(params.device)
        self.dtype = resolve_dtype(params.dtype, self.device)
        started = time.perf_counter()
        try:
            self.processor = ImageOnlyQwenVLProcessor.from_pretrained(
                params.model, local_files_only=params.local_files_only
            )
            kwargs: dict[str, Any] = {"dtype": self.dtype, "local_files_only": params.local_files_only}
            if params.attn_implementation:
                kwargs["attn_implementation"] = params.attn_implementation
            if self.device.startswith("cuda"):
                kwargs["device_map"] = self.device
            self.step = is_step_checkpoint(params.model, params.local_files_only)
            model_class: Any = Qwen2_5_VLForConditionalGeneration
            if self.step:
                model_class = StepQwenVLForConditionalGeneration
            self.model = model_class.from_pretrained(params.model, **kwargs)
        except (OSError, ValueError) as exc:
            raise UserError(
                f"cannot load the Qwen2.5-VL checkpoint '{params.model}': {exc}",
                hint="params.model must be a folder with config.json, weights, tokenizer, "
                "preprocessor config and chat template, or a hub id available offline",
            ) from exc
        if not self.device.startswith("cuda"):
            self.model.to(self.device)
        self.model.eval()
        if self.processor.chat_template is None and getattr(self.processor.tokenizer, "chat_template", None):
            self.processor.chat_template = self.processor.tokenizer.chat_template
        if self.processor.chat_template is None:
            raise UserError(
                f"the checkpoint '{params.model}' has no chat template",
                hint="copy chat_template.json (or .jinja) from the base Qwen2.5-VL checkpoint into it",
            )
        self._images_kwargs: dict[str, Any] = {}
        if params.min_pixels or params.max_pixels:
            size = dict(self.processor.image_processor.size)
            if params.min_pixels:
                size["shortest_edge"] = params.min_pixels
            if params.max_pixels:
                size["longest_edge"] = params.max_pixels
            self._images_kwargs["size"] = size
        self.eos_ids = self._eos_ids()
        log.info(
            "loaded %s on %s (%s) in %.1f s", params.model, self.device, self.dtype,
            time.perf_counter() - started,
        )

    def _eos_ids(self) -> set[int]:
        ids = self.model.generation_config.eos_token_id
        if ids is None:
            ids = self.processor.tokenizer.eos_token_id
        if ids is None:
            return set()
        return {int(i) for i in (ids if isinstance(ids, (list, tuple)) else [ids])}

    def __repr__(self) -> str:
        kind = ", step" if self.step else ""
        return f"QwenVLBackend(model={self.params.model!r}, device={self.device!r}, dtype={self.dtype}{kind})"

    def encode(self, prompt: Prompt) -> Any:
        """The model inputs for ``prompt`` (token ids, pixel values, grids) on the device."""
        if self.step:
            messages, views, maps = step_chat_messages(prompt)
            inputs = encode_chat(self.processor, messages, views, maps, self.model.config,
                                 add_generation_prompt=True, images_kwargs=self._images_kwargs)
            inputs.pop("labels")
            return {k: v.to(self.model.device) for k, v in inputs.items()}
        messages, images = chat_messages(prompt)
        text = self.processor.apply_chat_template(messages, tokenize=False, add_generation_prompt=True)
        kwargs: dict[str, Any] = {"text": [text], "return_tensors": "pt"}
        if images:
            kwargs["images"] = images
            kwargs.update(self._images_kwargs)
        return self.processor(**kwargs).to(self.model.device)

    @torch.inference_mode()
    def complete(self, prompt: Prompt, generation: GenerationParams, seed: int) -> Completion:
        started = time.perf_counter()
        inputs = self.encode(prompt)
        sample = generation.temperature > 0
        kwargs: dict[str, Any] = {"max_new_tokens": generation.max_new_tokens, "do_sample": sample}
        if sample:
            torch.manual_seed(seed)
            kwargs.update(temperature=generation.temperature, top_p=generation.top_p, top_k=generation.top_k)
        else:
            kwargs.update(temperature=None, top_p=None, top_k=None)
        pad = self.processor.tokenizer.pad_token_id
        if pad is not None:
            kwargs["pad_token_id"] = pad
        output = self.model.generate(**inputs, **kwargs)
        prompt_length = int(inputs["input_ids"].shape[1])
        new_tokens = output[0, prompt_length:].tolist()
        count = len(new_tokens)
        for i, token in enumerate(new_tokens):
            if token in self.eos_ids:
                count = i + 1
                break
        text = self.processor.tokenizer.decode(new_tokens[:count], skip_special_tokens=True)
        return Completion(
            text=text,
            tokens_in=prompt_length,
            tokens_out=count,
            latency_ms=(time.perf_counter() - started) * 1000.0,
        )

    def close(self) -> None:
        self.model = None  # type: ignore[assignment]
        if self.device.startswith("cuda"):
            torch.cuda.empty_cache()
