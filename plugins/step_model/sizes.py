"""The STEP model at the paper's sizes, built on PyTorch's meta device (no weights, no memory).

:data:`PUBLISHED` holds the dimensions of Qwen2.5-VL-7B-Instruct and -3B-Instruct as their
``config.json`` on the hub gives them, and :data:`PUBLISHED_PARAMETERS` the stock models'
parameter counts as the hub reports them (8.29B and 3.75B). :func:`build_on_meta` builds the
stock or the STEP model from them: every shape is real, no tensor holds data, so a shape mistake,
a part that no rule names or a memory plan that cannot fit shows up in seconds on a CPU.
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from transformers import Qwen2_5_VLConfig, Qwen2_5_VLForConditionalGeneration

from .model import BOUNDARY_TOKENS, StepQwenVLConfig, StepQwenVLForConditionalGeneration, model_parts

_VISION = {"depth": 32, "hidden_size": 1280, "intermediate_size": 3420, "num_heads": 16, "patch_size": 14,
           "spatial_merge_size": 2, "temporal_patch_size": 2, "window_size": 112,
           "fullatt_block_indexes": [7, 15, 23, 31], "hidden_act": "silu", "in_chans": 3, "tokens_per_second": 2}
_TOKENS = {"bos_token_id": 151643, "eos_token_id": 151645, "vision_start_token_id": 151652,
           "vision_end_token_id": 151653, "image_token_id": 151655, "video_token_id": 151656}
_TEXT_COMMON = {"max_position_embeddings": 128000, "rms_norm_eps": 1e-6, "hidden_act": "silu",
                "rope_parameters": {"rope_type": "default", "rope_theta": 1000000.0, "mrope_section": [16, 24, 24]}}

#: Qwen2.5-VL's published dimensions by size (the hub's ``config.json`` of the Instruct models).
PUBLISHED: dict[str, dict[str, Any]] = {
    "7b": {"text": {**_TEXT_COMMON, "hidden_size": 3584, "intermediate_size": 18944, "num_hidden_layers": 28,
                    "num_attention_heads": 28, "num_key_value_heads": 4, "vocab_size": 152064},
           "vision": {**_VISION, "out_hidden_size": 3584}, "tie_word_embeddings": False},
    "3b": {"text": {**_TEXT_COMMON, "hidden_size": 2048, "intermediate_size": 11008, "num_hidden_layers": 36,
                    "num_attention_heads": 16, "num_key_value_heads": 2, "vocab_size": 151936},
           "vision": {**_VISION, "out_hidden_size": 2048}, "tie_word_embeddings": True},
}
#: The stock models' parameter counts as the hub lists them (safetensors metadata; 8.29B and 3.75B).
PUBLISHED_PARAMETERS: dict[str, int] = {"7b": 8_292_166_656, "3b": 3_754_622_976}


#: Tokens in Qwen2.5-VL's tokenizer (ids 0…151664); ``step-model init`` appends its four after them.
QWEN_TOKENIZER_SIZE = 151665


def stock_config(size: str | dict[str, Any]) -> Qwen2_5_VLConfig:
    """The stock Qwen2.5-VL config of ``size`` (``7b``, ``3b``, or dimensions shaped like
    :data:`PUBLISHED`'s entries)."""
    dims = PUBLISHED[size] if isinstance(size, str) else size
    tokens = dims.get("tokens", _TOKENS)
    text = {**copy.deepcopy(dims["text"]), "tie_word_embeddings": dims["tie_word_embeddings"], **tokens}
    return Qwen2_5_VLConfig(text_config=text, vision_config=copy.deepcopy(dims["vision"]),
                            tie_word_embeddings=dims["tie_word_embeddings"], **tokens)


def step_config(size: str | dict[str, Any]) -> StepQwenVLConfig:
    """The STEP config of ``size``: the stock one plus four added tokens (the boundary tokens and
    ``<|map_pad|>``), as ``step-model init`` adds them to the vocabulary's end."""
    stock = stock_config(size).to_dict()
    for key in ("architectures", "model_type", "transformers_version"):
        stock.pop(key, None)
    vocab = stock["text_config"]["vocab_size"]
    first = min(QWEN_TOKENIZER_SIZE, vocab - 4)  # spare embedding rows past the tokenizer: no resize
    return StepQwenVLConfig(**stock, step_dual_stream=True, map_token_id=first + len(BOUNDARY_TOKENS),
                            boundary_token_ids=list(range(first, first + len(BOUNDARY_TOKENS))))


def build_on_meta(size: str, step: bool = True) -> torch.nn.Module:
    """The STEP (or, with ``step=False``, the stock) model of ``size`` on the meta device."""
    with torch.device("meta"):
        if step:
            return StepQwenVLForConditionalGeneration(step_config(size))
        return Qwen2_5_VLForConditionalGeneration(stock_config(size))


def unique_parameters(model: torch.nn.Module) -> int:
    """Parameters counted once (tied weights are one tensor)."""
    return sum(p.numel() for p in model.parameters())


def part_counts(model: torch.nn.Module) -> dict[str, int]:
    """Parameters per part of :data:`~step_plugins.step_model.model.PART_PREFIXES` (tied weights once)."""
    return {part: sum(p.numel() for _, p in params) for part, params in model_parts(model).items()}
