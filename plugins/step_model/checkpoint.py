"""STEP checkpoints: :func:`is_step_checkpoint`, and :func:`init_step_checkpoint`, a STEP checkpoint
folder made from a base Qwen2.5-VL checkpoint.

What it adds to the base:

* four special tokens: ``<|step_inst|>``, ``<|step_map|>``, ``<|step_view|>`` (the boundary
  tokens s_inst, s_map, s_view) and ``<|map_pad|>`` (the map's placeholder);
* ``model.map_visual``: a deep copy of ``model.visual`` (map encoder f_psi and, as its merger, the
  map projector g_m, which therefore starts as a copy of the view merger g_v);
* ``model.step_boundary``: the boundary embeddings, each initialised to the mean embedding of
  its word (``Instruction``, ``map``, ``view``) in the base vocabulary;
* a chat template (:data:`STEP_CHAT_TEMPLATE`) that lays the user turn out as eq. 6;
* ``step_dual_stream: true`` and the token ids in ``config.json`` (model type
  ``step_qwen2_5_vl``), and the new tokens suppressed in ``generation_config.json``.

The weights are saved in float32 or the base's dtype. Everything else (tokenizer files, image
processor config, generation config) is the base's.
"""

from __future__ import annotations

import copy
from pathlib import Path

import torch

from step_framework.errors import UserError

from .model import BOUNDARY_TOKENS, MAP_TOKEN, StepQwenVLConfig, StepQwenVLForConditionalGeneration, is_step_config
from .processor import ImageOnlyQwenVLProcessor

#: Where each boundary embedding starts: the mean embedding of this word's tokens.
BOUNDARY_SEEDS = ("Instruction", "map", "view")

#: The STEP chat template. A user turn becomes ``<|step_inst|> text``, then every ``map`` part
#: as ``<|step_map|><|vision_start|><|map_pad|><|vision_end|>``, then every ``image`` part (the
#: view) as ``<|step_view|><|vision_start|><|image_pad|><|vision_end|>``: H_t of eq. 6. Other
#: turns are Qwen's; as in Qwen2.5-VL's own template a chat without a system turn gets the
#: default one.
STEP_CHAT_TEMPLATE = (
    "{% for message in messages %}"
    "{% if loop.first and message['role'] != 'system' %}"
    "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n{% endif %}"
    "<|im_start|>{{ message['role'] }}\n"
    "{% if message['role'] == 'user' %}<|step_inst|>{% endif %}"
    "{% if message['content'] is string %}{{ message['content'] }}{% else %}"
    "{% for part in message['content'] %}{% if part['type'] == 'text' %}{{ part['text'] }}{% endif %}{% endfor %}"
    "{% for part in message['content'] %}{% if part['type'] == 'map' %}"
    "<|step_map|><|vision_start|><|map_pad|><|vision_end|>{% endif %}{% endfor %}"
    "{% for part in message['content'] %}{% if part['type'] == 'image' %}"
    "<|step_view|><|vision_start|><|image_pad|><|vision_end|>{% endif %}{% endfor %}"
    "{% endif %}<|im_end|>\n{% endfor %}"
    "{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}"
)


def is_step_checkpoint(model: str | Path, local_files_only: bool = False) -> bool:
    """Whether ``model`` (folder or hub id) is a STEP checkpoint (read from its ``config.json``)."""
    from transformers import PretrainedConfig

    config, _ = PretrainedConfig.get_config_dict(str(model), local_files_only=local_files_only)
    return is_step_config(config)


def _base_config(base: str | Path, local_files_only: bool) -> dict:
    from transformers import PretrainedConfig

    try:
        config, _ = PretrainedConfig.get_config_dict(str(base), local_files_only=local_files_only)
    except (OSError, ValueError) as exc:
        raise UserError(
            f"cannot read the base checkpoint '{base}': {exc}",
            hint="--base must be a Qwen2.5-VL folder (config.json, weights, tokenizer, processor config) "
            "or a hub id available offline",
        ) from exc
    if is_step_config(config):
        raise UserError(f"'{base}' is already a STEP checkpoint", hint="give the Qwen2.5-VL checkpoint it came from")
    if config.get("model_type") != "qwen2_5_vl":
        raise UserError(
            f"'{base}' is a '{config.get('model_type')}' checkpoint, not Qwen2.5-VL",
            hint="the STEP model is built on Qwen2.5-VL (model_type qwen2_5_vl)",
        )
    return config


def init_step_checkpoint(base: str | Path, out: Path, local_files_only: bool = True) -> Path:
    """Write a STEP checkpoint built from the Qwen2.5-VL checkpoint ``base`` to ``out``.

    Raises :class:`UserError` when ``base`` cannot be read or is not a Qwen2.5-VL checkpoint,
    or when ``out`` exists and is not empty.
    """
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise UserError(f"the output folder '{out}' exists and is not empty", hint="give a new or empty folder")
    base_config = _base_config(base, local_files_only)
    try:
        processor = ImageOnlyQwenVLProcessor.from_pretrained(str(base), local_files_only=local_files_only)
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot load the processor of '{base}': {exc}",
                        hint="the base folder needs tokenizer files and a processor config") from exc
    tokenizer = processor.tokenizer
    seeds = [tokenizer.encode(word, add_special_tokens=False) for word in BOUNDARY_SEEDS]
    tokenizer.add_special_tokens(
        {"extra_special_tokens": [*BOUNDARY_TOKENS, MAP_TOKEN]}, replace_extra_special_tokens=False
    )
    boundary_ids = [tokenizer.convert_tokens_to_ids(t) for t in BOUNDARY_TOKENS]
    map_id = tokenizer.convert_tokens_to_ids(MAP_TOKEN)

    fields = {k: v for k, v in base_config.items() if k not in {"architectures", "model_type", "transformers_version"}}
    config = StepQwenVLConfig(**fields, step_dual_stream=True, map_token_id=map_id, boundary_token_ids=boundary_ids)
    from transformers.utils import logging as hf_logging

    verbosity = hf_logging.get_verbosity()
    hf_logging.set_verbosity_error()  # the map tower and boundary rows are "missing" by design
    try:
        model = StepQwenVLForConditionalGeneration.from_pretrained(
            str(base), config=config, dtype="auto", local_files_only=local_files_only,
        )
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot load the weights of '{base}': {exc}",
                        hint="the base folder needs its safetensors weights") from exc
    finally:
        hf_logging.set_verbosity(verbosity)
    with torch.no_grad():
        model.model.map_visual = copy.deepcopy(model.model.visual)
        if len(tokenizer) > model.config.text_config.vocab_size:
            model.resize_token_embeddings(len(tokenizer), mean_resizing=False)
        embeddings = model.get_input_embeddings().weight
        boundary = torch.stack([embeddings[ids].mean(dim=0) for ids in seeds])
        model.model.step_boundary.weight.copy_(boundary.to(model.model.step_boundary.weight.dtype))
    suppressed = list(getattr(model.generation_config, "suppress_tokens", None) or [])
    model.generation_config.suppress_tokens = sorted({*suppressed, *boundary_ids, map_id})

    out.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(out)
    processor.chat_template = STEP_CHAT_TEMPLATE
    tokenizer.chat_template = STEP_CHAT_TEMPLATE
    processor.save_pretrained(out)
    return out
