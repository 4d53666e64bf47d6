"""The STEP model: config flag, round trip, the map stream as a copy of the vision tower, eq. 6."""

from __future__ import annotations

import json

import pytest
import torch

from step_plugins.learning.encode import encode_sample
from step_plugins.step_model.model import (
    BOUNDARY_TOKENS,
    MAP_TOKEN,
    StepQwenVLConfig,
    StepQwenVLForConditionalGeneration,
    is_step_config,
)

from ..conftest import make_sample


def _inputs(processor, config, dataset_dir, sample):
    encoded = encode_sample(sample, dataset_dir, processor, config)
    encoded.pop("labels")
    return encoded


def test_config_flag_survives_save_and_load(tiny_step, tmp_path):
    raw = json.loads((tiny_step / "config.json").read_text())
    assert raw["step_dual_stream"] is True and raw["model_type"] == "step_qwen2_5_vl"
    config = StepQwenVLConfig.from_pretrained(tiny_step)
    assert is_step_config(config) and is_step_config(raw)
    assert len(config.boundary_token_ids) == 3 and config.map_token_id is not None
    config.save_pretrained(tmp_path)
    again = StepQwenVLConfig.from_pretrained(tmp_path)
    assert (again.step_dual_stream, again.map_token_id, again.boundary_token_ids) == (
        True, config.map_token_id, config.boundary_token_ids)


def test_round_trip_gives_identical_logits(step_model, step_processor, dataset_dir, stream_a, tmp_path):
    inputs = _inputs(step_processor, step_model.config, dataset_dir, stream_a)
    with torch.no_grad():
        step_model.model.step_boundary.weight.add_(0.5)  # a trained-looking state, not the init's
        before = step_model(**inputs).logits
        step_model.save_pretrained(tmp_path / "saved")
        loaded, info = StepQwenVLForConditionalGeneration.from_pretrained(tmp_path / "saved", output_loading_info=True)
        after = loaded.eval()(**inputs).logits
        step_model.model.step_boundary.weight.sub_(0.5)
    assert not any(info[k] for k in ("missing_keys", "unexpected_keys", "mismatched_keys"))
    assert torch.equal(before, after)


def test_map_encoder_starts_as_an_exact_copy_and_is_separate(tiny_step):
    model = StepQwenVLForConditionalGeneration.from_pretrained(tiny_step)
    view, mapped = model.model.visual.state_dict(), model.model.map_visual.state_dict()
    assert view.keys() == mapped.keys()
    assert all(torch.equal(view[k], mapped[k]) for k in view)
    assert model.model.map_visual.merger is not model.model.visual.merger  # the map projector
    assert all(a.data_ptr() != b.data_ptr() for a, b in zip(model.model.visual.parameters(),
                                                           model.model.map_visual.parameters()))
    with torch.no_grad():
        model.model.map_visual.merger.mlp[0].weight.add_(1.0)
    assert not torch.equal(model.model.visual.merger.mlp[0].weight, model.model.map_visual.merger.mlp[0].weight)
    assert torch.equal(model.model.visual.merger.mlp[0].weight, view["merger.mlp.0.weight"])


def test_boundary_tokens_follow_eq_6(step_model, step_processor, dataset_dir, stream_a):
    """[s_inst; X_inst; s_map; Z_map; s_view; Z_vis] inside the user turn."""
    ids = _inputs(step_processor, step_model.config, dataset_dir, stream_a)["input_ids"][0].tolist()
    tokenizer = step_processor.tokenizer
    s_inst, s_map, s_view = (tokenizer.convert_tokens_to_ids(t) for t in BOUNDARY_TOKENS)
    assert [s_inst, s_map, s_view] == step_model.config.boundary_token_ids
    map_pad, image_pad = step_model.config.map_token_id, step_model.config.image_token_id
    assert ids.count(s_inst) == ids.count(s_map) == ids.count(s_view) == 1
    i, m, v = ids.index(s_inst), ids.index(s_map), ids.index(s_view)
    instruction = tokenizer.decode(ids[i + 1:m])
    assert instruction.startswith("Instruction: Put an apple in the fridge.")
    map_block = ids[m + 1:v]
    assert set(map_block) - {map_pad} == {step_model.config.vision_start_token_id, step_model.config.vision_end_token_id}
    assert map_pad in map_block and image_pad not in map_block
    view_block = ids[v + 1:ids.index(tokenizer.convert_tokens_to_ids("<|im_end|>"), v)]
    assert image_pad in view_block and map_pad not in view_block
    assert tokenizer.convert_tokens_to_ids(MAP_TOKEN) == map_pad


def test_boundary_embeddings_come_from_step_boundary(step_model, step_processor, dataset_dir, stream_a):
    ids = _inputs(step_processor, step_model.config, dataset_dir, stream_a)["input_ids"]
    embeds = step_model.model.embed_with_boundaries(ids)
    for k, token in enumerate(step_model.config.boundary_token_ids):
        at = (ids[0] == token).nonzero()[0, 0]
        assert torch.equal(embeds[0, at], step_model.model.step_boundary.weight[k])


def test_map_features_go_through_the_map_stream(tiny_step, step_processor, dataset_dir, stream_a):
    model = StepQwenVLForConditionalGeneration.from_pretrained(tiny_step).eval()
    both = _inputs(step_processor, model.config, dataset_dir, stream_a)
    view_only = _inputs(step_processor, model.config, dataset_dir,
                        make_sample(["t0001-g00-view.png"], "Where is the fridge?", "Left."))
    first_map = int((both["input_ids"][0] == model.config.map_token_id).nonzero()[0, 0])
    with torch.no_grad():
        reference, reference_view = model(**both).logits, model(**view_only).logits
        for p in model.model.map_visual.parameters():
            p.add_(0.05 * torch.randn_like(p))
        perturbed, perturbed_view = model(**both).logits, model(**view_only).logits
    assert torch.equal(reference[0, :first_map], perturbed[0, :first_map])  # text before the map: untouched
    assert not torch.allclose(reference[0, first_map:], perturbed[0, first_map:])
    assert torch.equal(reference_view, perturbed_view)  # no map: the map tower is not used


def test_the_view_goes_through_the_vision_tower_only(tiny_step, step_processor, dataset_dir):
    model = StepQwenVLForConditionalGeneration.from_pretrained(tiny_step).eval()
    map_only = _inputs(step_processor, model.config, dataset_dir,
                       make_sample(["t0001-g00-north.png"], "Which way are you facing?", "90"))
    assert "pixel_values" not in map_only and "map_pixel_values" in map_only
    with torch.no_grad():
        reference = model(**map_only).logits
        for p in model.model.visual.parameters():
            p.add_(0.05 * torch.randn_like(p))
        assert torch.equal(reference, model(**map_only).logits)


def test_map_gets_the_rotary_positions_of_an_image(step_model, step_processor, dataset_dir, stream_a):
    """The stock model's positions for the same sequence with the map as an ordinary image."""
    inputs = _inputs(step_processor, step_model.config, dataset_dir, stream_a)
    ids = inputs["input_ids"]
    positions, _ = step_model.model.get_rope_index(ids, image_grid_thw=inputs["image_grid_thw"],
                                                   map_grid_thw=inputs["map_grid_thw"])
    as_image = ids.masked_fill(ids == step_model.config.map_token_id, step_model.config.image_token_id)
    types = (as_image == step_model.config.image_token_id).int()
    stock, _ = super(type(step_model.model), step_model.model).get_rope_index(
        as_image, types, torch.cat([inputs["map_grid_thw"], inputs["image_grid_thw"]]))
    assert torch.equal(positions, stock)
    map_rows = positions[:, 0, ids[0] == step_model.config.map_token_id]
    assert (map_rows[1].max() > map_rows[1].min()) and (map_rows[0].max() == map_rows[0].min())


def test_generate_with_cache_matches_step_by_step_forward(step_model, step_processor, dataset_dir, stream_a):
    sample = dict(stream_a, messages=stream_a["messages"][:-1])
    inputs = _inputs(step_processor, step_model.config, dataset_dir, sample)
    suppressed = step_model.generation_config.suppress_tokens
    with torch.no_grad():
        generated = step_model.generate(**inputs, max_new_tokens=6, do_sample=False)
        ids = inputs["input_ids"]
        for _ in range(6):
            step = {**inputs, "input_ids": ids, "attention_mask": torch.ones_like(ids), "mm_token_type_ids": None}
            logits = step_model(**step, use_cache=False).logits[:, -1]
            logits[:, suppressed] = float("-inf")
            ids = torch.cat([ids, logits.argmax(-1, keepdim=True)], dim=1)
    assert torch.equal(generated, ids)
    assert not set(generated[0, inputs["input_ids"].shape[1]:].tolist()) & set(suppressed)


def test_map_tokens_without_map_pixels_are_an_error(step_model, step_processor, dataset_dir, stream_a):
    inputs = _inputs(step_processor, step_model.config, dataset_dir, stream_a)
    inputs.pop("map_pixel_values")
    with pytest.raises(ValueError, match="no map_pixel_values"):
        step_model(**inputs)


def test_model_parts_cover_every_parameter_once(step_model):
    from step_plugins.step_model.model import model_parts

    parts = model_parts(step_model)
    names = [name for members in parts.values() for name, _ in members]
    assert len(names) == len(set(names)) == len(list(step_model.named_parameters()))
    assert all(parts[k] for k in parts)
    assert all(".merger." in n for n, _ in parts["map_projector"] + parts["view_projector"])
    assert not any(".merger." in n for n, _ in parts["map_encoder"] + parts["view_encoder"])
    assert [n for n, _ in parts["boundary"]] == ["model.step_boundary.weight"]


def test_loss_reaches_the_boundary_rows_and_both_projectors(tiny_step, step_processor, dataset_dir, stream_a):
    model = StepQwenVLForConditionalGeneration.from_pretrained(tiny_step).train()
    encoded = encode_sample(stream_a, dataset_dir, step_processor, model.config)
    model(**encoded).loss.backward()
    assert (model.model.step_boundary.weight.grad.abs().sum(dim=1) > 0).all()
    for merger in (model.model.map_visual.merger, model.model.visual.merger):
        assert merger.mlp[0].weight.grad.abs().sum() > 0
    embed_grad = model.get_input_embeddings().weight.grad
    assert (embed_grad[model.config.boundary_token_ids] == 0).all()  # boundary rows live in step_boundary
