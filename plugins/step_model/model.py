"""The STEP model: Qwen2.5-VL with a second vision stream for the map (eq. 4–6).

``H_t = [s_inst; X_inst; s_map; Z_map; s_view; Z_vis]``:

* ``Z_vis`` — the egocentric view, through the stock vision tower ``model.visual`` (its merger
  ``model.visual.merger`` is the view projector g_v), placed on ``<|image_pad|>`` tokens.
* ``Z_map`` — the map, through ``model.map_visual``, a second vision tower initialised as a deep
  copy of ``model.visual`` (its merger ``model.map_visual.merger`` is the map projector g_m, so the
  projector starts as a copy of the view merger), placed on ``<|map_pad|>`` tokens.
* ``s_inst``, ``s_map``, ``s_view`` — three special tokens of the vocabulary whose input
  embeddings are *not* rows of ``embed_tokens`` but the three rows of ``model.step_boundary``
  (a learned ``nn.Embedding(3, hidden)``), spliced in wherever the token ids appear. The chat
  template of a STEP checkpoint places them (see :mod:`step_plugins.step_model.checkpoint`).

Why tokens and not free parameters inserted into the sequence: a boundary token is an ordinary
text position, so Qwen's 3D rotary positions (mrope) stay exactly what ``get_rope_index``
computes for any token; the KV cache, attention masks, padding and ``generate()`` need no
changes; and the trainer can train the boundary rows on their own (a separate parameter) while
freezing or LoRA-wrapping the LLM. Map pads count as image tokens for the rotary positions
(``mm_token_type_ids`` = 1), with the image and map grids merged in sequence order, so a map
gets the same 2D positions a second image would get in the stock model.

Import this module only where a STEP checkpoint is used; it needs transformers and torch only.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn
from transformers import AutoConfig, Qwen2_5_VLConfig, Qwen2_5_VLForConditionalGeneration
from transformers.models.qwen2_5_vl.modeling_qwen2_5_vl import (
    Qwen2_5_VisionTransformerPretrainedModel,
    Qwen2_5_VLModel,
    Qwen2_5_VLPreTrainedModel,
    Qwen2_5_VLTextModel,
)

#: The added special tokens, in the order of ``StepQwenVLConfig.boundary_token_ids``.
BOUNDARY_TOKENS = ("<|step_inst|>", "<|step_map|>", "<|step_view|>")
#: The placeholder the map's features replace (one per merged map patch).
MAP_TOKEN = "<|map_pad|>"
STEP_MODEL_TYPE = "step_qwen2_5_vl"


class StepQwenVLConfig(Qwen2_5_VLConfig):
    """Qwen2.5-VL config plus the STEP fields (``step_dual_stream`` marks a STEP checkpoint).

    ``boundary_token_ids`` are the ids of s_inst, s_map, s_view; ``map_token_id`` the id of
    ``<|map_pad|>``. The map tower has the same architecture as the view tower
    (``vision_config``).
    """

    model_type = STEP_MODEL_TYPE

    step_dual_stream: bool = True
    map_token_id: int | None = None
    boundary_token_ids: list[int] | None = None


def is_step_config(config: Any) -> bool:
    """Whether a config (object or ``config.json`` dict) is a STEP checkpoint's."""
    if isinstance(config, dict):
        return bool(config.get("step_dual_stream"))
    return bool(getattr(config, "step_dual_stream", False))


class StepQwenVLModel(Qwen2_5_VLModel):
    """``Qwen2_5_VLModel`` with the map tower, the boundary embeddings and eq. 6's splicing."""

    config_class = StepQwenVLConfig
    config: StepQwenVLConfig

    def __init__(self, config: StepQwenVLConfig) -> None:
        Qwen2_5_VLPreTrainedModel.__init__(self, config)  # the stock modules, built once, as the stock class does
        self.visual = Qwen2_5_VisionTransformerPretrainedModel._from_config(config.vision_config)
        self.language_model = Qwen2_5_VLTextModel._from_config(config.text_config)
        self.rope_deltas = None
        self.map_visual = Qwen2_5_VisionTransformerPretrainedModel._from_config(config.vision_config)
        self.step_boundary = nn.Embedding(len(BOUNDARY_TOKENS), config.text_config.hidden_size)
        self.post_init()

    # -- token bookkeeping ---------------------------------------------------------------
    def token_types(self, input_ids: torch.Tensor) -> torch.Tensor:
        """``mm_token_type_ids``: 1 on image and map pads (2D rotary positions), 2 on video, 0 else."""
        types = torch.zeros_like(input_ids, dtype=torch.int32)
        types[(input_ids == self.config.image_token_id) | (input_ids == self.config.map_token_id)] = 1
        types[input_ids == self.config.video_token_id] = 2
        return types

    def sequence_grids(
        self,
        input_ids: torch.Tensor,
        image_grid_thw: torch.Tensor | None,
        map_grid_thw: torch.Tensor | None,
        attention_mask: torch.Tensor | None = None,
    ) -> torch.Tensor | None:
        """The image and map grids merged in the order their pads appear, row by row."""
        if map_grid_thw is None:
            return image_grid_thw
        views = iter(image_grid_thw if image_grid_thw is not None else [])
        maps = iter(map_grid_thw)
        merged = []
        image_id, map_id = self.config.image_token_id, self.config.map_token_id
        for row, ids in enumerate(input_ids):
            if attention_mask is not None and attention_mask.ndim == 2:
                ids = ids[attention_mask[row].bool()]
            pads = (ids == image_id) | (ids == map_id)
            previous = torch.cat([ids.new_full((1,), -1), ids[:-1]])
            for start in torch.nonzero(pads & (ids != previous)).flatten().tolist():
                merged.append(next(maps) if int(ids[start]) == map_id else next(views))
        return torch.stack(merged) if merged else None

    def embed_with_boundaries(self, input_ids: torch.Tensor) -> torch.Tensor:
        """Token embeddings with the boundary tokens' rows taken from ``step_boundary``."""
        embeds = self.get_input_embeddings()(input_ids)
        for k, token_id in enumerate(self.config.boundary_token_ids or ()):
            mask = (input_ids == token_id).unsqueeze(-1)
            embeds = torch.where(mask, self.step_boundary.weight[k].to(embeds.dtype), embeds)
        return embeds

    def get_map_features(self, map_pixel_values: torch.Tensor, map_grid_thw: torch.Tensor) -> torch.Tensor:
        """Z_map: the map tower (its merger is the map projector), one row per map pad."""
        pixels = map_pixel_values.type(self.map_visual.dtype)
        return self.map_visual(pixels, grid_thw=map_grid_thw, return_dict=True).pooler_output

    def get_rope_index(self, input_ids: torch.LongTensor, mm_token_type_ids: torch.IntTensor | None = None,
                       image_grid_thw: torch.LongTensor | None = None, *args: Any,
                       map_grid_thw: torch.LongTensor | None = None, attention_mask: torch.Tensor | None = None,
                       **kwargs: Any) -> tuple[torch.Tensor, torch.Tensor]:
        """Stock rotary index with map pads counted as images (grids merged in sequence order)."""
        grids = self.sequence_grids(input_ids, image_grid_thw, map_grid_thw, attention_mask)
        return super().get_rope_index(
            input_ids, self.token_types(input_ids), grids, *args, attention_mask=attention_mask, **kwargs
        )

    def forward(  # type: ignore[override]
        self,
        input_ids: torch.LongTensor | None = None,
        attention_mask: torch.Tensor | None = None,
        position_ids: torch.LongTensor | None = None,
        cache: Any = None,
        inputs_embeds: torch.Tensor | None = None,
        use_cache: bool | None = None,
        pixel_values: torch.Tensor | None = None,
        pixel_values_videos: torch.Tensor | None = None,
        image_grid_thw: torch.LongTensor | None = None,
        video_grid_thw: torch.LongTensor | None = None,
        mm_token_type_ids: torch.IntTensor | None = None,
        second_per_grid_ts: torch.Tensor | None = None,
        mm_encoder_outputs: dict[str, Any] | None = None,
        map_pixel_values: torch.Tensor | None = None,
        map_grid_thw: torch.LongTensor | None = None,
        **kwargs: Any,
    ) -> Any:
        """The stock forward, after splicing s_* and Z_map into the embeddings (needs ``input_ids``)."""
        if input_ids is not None:
            if inputs_embeds is None:
                inputs_embeds = self.embed_with_boundaries(input_ids)
            mm_token_type_ids = self.token_types(input_ids)
            map_mask = input_ids == self.config.map_token_id
            if map_pixel_values is not None and bool(map_mask.any()):
                features = self.get_map_features(map_pixel_values, map_grid_thw)
                features = features.to(inputs_embeds.device, inputs_embeds.dtype)
                if features.shape[0] != int(map_mask.sum()):
                    raise ValueError(
                        f"map features and map tokens do not match: {features.shape[0]} rows for "
                        f"{int(map_mask.sum())} {MAP_TOKEN} tokens"
                    )
                inputs_embeds = inputs_embeds.masked_scatter(map_mask.unsqueeze(-1), features)
            elif bool(map_mask.any()) and (cache is None or cache.get_seq_length() == 0):
                raise ValueError(f"the input has {MAP_TOKEN} tokens but no map_pixel_values")
            if position_ids is None:
                position_ids = self.compute_3d_position_ids(
                    input_ids=input_ids,
                    image_grid_thw=self.sequence_grids(input_ids, image_grid_thw, map_grid_thw, attention_mask),
                    video_grid_thw=video_grid_thw,
                    inputs_embeds=inputs_embeds,
                    attention_mask=attention_mask,
                    cache=cache,
                    second_per_grid_ts=second_per_grid_ts,
                    mm_token_type_ids=mm_token_type_ids,
                )
        return super().forward(
            input_ids=input_ids,
            attention_mask=attention_mask,
            position_ids=position_ids,
            cache=cache,
            inputs_embeds=inputs_embeds,
            use_cache=use_cache,
            pixel_values=pixel_values,
            pixel_values_videos=pixel_values_videos,
            image_grid_thw=image_grid_thw,
            video_grid_thw=video_grid_thw,
            mm_token_type_ids=mm_token_type_ids,
            second_per_grid_ts=second_per_grid_ts,
            mm_encoder_outputs=mm_encoder_outputs,
            **kwargs,
        )


class StepQwenVLForConditionalGeneration(Qwen2_5_VLForConditionalGeneration):
    """The STEP planner model: ``Qwen2_5_VLForConditionalGeneration`` over :class:`StepQwenVLModel`.

    Extra inputs ``map_pixel_values`` / ``map_grid_thw`` (the map image, processed like a view)
    travel through ``forward``'s keyword arguments to the inner model; ``generate()`` takes them
    too and uses them in the prefill only.
    """

    config_class = StepQwenVLConfig
    config: StepQwenVLConfig

    def __init__(self, config: StepQwenVLConfig) -> None:
        Qwen2_5_VLPreTrainedModel.__init__(self, config)  # not the parent's: it would build a stock model
        self.model = StepQwenVLModel(config)
        self.lm_head = nn.Linear(config.text_config.hidden_size, config.text_config.vocab_size, bias=False)
        self.post_init()

    def forward(  # type: ignore[override]
        self,
        input_ids: torch.LongTensor | None = None,
        attention_mask: torch.Tensor | None = None,
        position_ids: torch.LongTensor | None = None,
        cache: Any = None,
        inputs_embeds: torch.Tensor | None = None,
        labels: torch.LongTensor | None = None,
        use_cache: bool | None = None,
        pixel_values: torch.Tensor | None = None,
        pixel_values_videos: torch.Tensor | None = None,
        image_grid_thw: torch.LongTensor | None = None,
        video_grid_thw: torch.LongTensor | None = None,
        mm_token_type_ids: torch.IntTensor | None = None,
        second_per_grid_ts: torch.Tensor | None = None,
        logits_to_keep: int | torch.Tensor = 0,
        mm_encoder_outputs: dict[str, Any] | None = None,
        map_pixel_values: torch.Tensor | None = None,
        map_grid_thw: torch.LongTensor | None = None,
        **kwargs: Any,
    ) -> Any:
        """The stock forward with the map inputs handed to :class:`StepQwenVLModel`."""
        if map_pixel_values is not None:
            kwargs["map_pixel_values"] = map_pixel_values
        if map_grid_thw is not None:
            kwargs["map_grid_thw"] = map_grid_thw
        return super().forward(
            input_ids=input_ids, attention_mask=attention_mask, position_ids=position_ids, cache=cache,
            inputs_embeds=inputs_embeds, labels=labels, use_cache=use_cache, pixel_values=pixel_values,
            pixel_values_videos=pixel_values_videos, image_grid_thw=image_grid_thw, video_grid_thw=video_grid_thw,
            mm_token_type_ids=mm_token_type_ids, second_per_grid_ts=second_per_grid_ts,
            logits_to_keep=logits_to_keep, mm_encoder_outputs=mm_encoder_outputs, **kwargs,
        )

    @property
    def map_visual(self) -> Qwen2_5_VisionTransformerPretrainedModel:
        return self.model.map_visual

    @property
    def step_boundary(self) -> nn.Embedding:
        return self.model.step_boundary

    def _prepare_position_ids_for_generation(self, inputs_tensor: torch.Tensor, model_kwargs: dict[str, Any]) -> Any:
        kwargs = dict(model_kwargs)
        ids = kwargs.get("input_ids", inputs_tensor)
        if isinstance(ids, torch.Tensor) and ids.ndim == 2 and not ids.is_floating_point():
            kwargs["mm_token_type_ids"] = self.model.token_types(ids)
            if kwargs.get("map_grid_thw") is not None:
                kwargs["image_grid_thw"] = self.model.sequence_grids(
                    ids, kwargs.get("image_grid_thw"), kwargs.pop("map_grid_thw"), kwargs.get("attention_mask")
                )
        return super()._prepare_position_ids_for_generation(inputs_tensor, kwargs)

    def prepare_inputs_for_generation(self, *args: Any, is_first_iteration: bool | None = False, **kwargs: Any) -> dict[str, Any]:
        inputs = super().prepare_inputs_for_generation(*args, is_first_iteration=is_first_iteration, **kwargs)
        if not is_first_iteration and kwargs.get("use_cache", True):
            inputs.pop("map_pixel_values", None)
        return inputs


#: The parts of a STEP model a freeze policy names, each a parameter-name prefix of
#: ``StepQwenVLForConditionalGeneration`` (``view_projector`` and ``map_projector`` are carved out of
#: their encoders; ``llm`` is the language model and ``lm_head``). The paper trains ``llm``, both
#: projectors and the boundary embeddings and freezes both encoders.
PART_PREFIXES: dict[str, tuple[str, ...]] = {
    "view_projector": ("model.visual.merger.",),
    "map_projector": ("model.map_visual.merger.",),
    "view_encoder": ("model.visual.",),
    "map_encoder": ("model.map_visual.",),
    "boundary": ("model.step_boundary.",),
    "llm": ("model.language_model.", "lm_head."),
}


def model_parts(model: nn.Module) -> dict[str, list[tuple[str, nn.Parameter]]]:
    """Every parameter of a STEP model in exactly one part of :data:`PART_PREFIXES` (first match)."""
    parts: dict[str, list[tuple[str, nn.Parameter]]] = {name: [] for name in PART_PREFIXES}
    for name, parameter in model.named_parameters():
        part = next((p for p, prefixes in PART_PREFIXES.items() if name.startswith(prefixes)), None)
        if part is None:
            raise ValueError(f"parameter '{name}' belongs to no part of the STEP model")
        parts[part].append((name, parameter))
    return parts


#: Weights on disk use Qwen's hub layout (``visual.*``, ``model.layers.*``), the layout
#: transformers writes and reads for Qwen2.5-VL; the STEP class gets the same renaming, with
#: its own modules (``model.map_visual``, ``model.step_boundary``) kept as they are.
CHECKPOINT_KEY_MAPPING = {
    r"^visual": "model.visual",
    r"^model(?!\.(language_model|visual|map_visual|step_boundary))": "model.language_model",
}


def _register() -> None:
    """Make transformers' Auto classes know a STEP checkpoint (``AutoConfig``, ``AutoModel``,
    ``AutoModelForImageTextToText``) and load its hub-layout weights."""
    from transformers import AutoModel, AutoModelForImageTextToText
    from transformers.conversion_mapping import get_checkpoint_conversion_mapping, register_checkpoint_conversion_mapping
    from transformers.core_model_loading import WeightRenaming

    for auto, target in ((AutoConfig, STEP_MODEL_TYPE), (AutoModel, StepQwenVLConfig),
                         (AutoModelForImageTextToText, StepQwenVLConfig)):
        entry = {AutoConfig: StepQwenVLConfig, AutoModel: StepQwenVLModel}.get(auto, StepQwenVLForConditionalGeneration)
        try:
            auto.register(target, entry)
        except ValueError:  # already registered (module reloaded)
            pass
    name = StepQwenVLForConditionalGeneration.__name__
    if get_checkpoint_conversion_mapping(name) is None:
        register_checkpoint_conversion_mapping(
            name, [WeightRenaming(source_patterns=k, target_patterns=v) for k, v in CHECKPOINT_KEY_MAPPING.items()]
        )


_register()
