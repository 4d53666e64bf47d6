"""The STEP model at the paper's sizes, on the meta device: parameter counts by part."""

from __future__ import annotations

import pytest
import torch

from step_plugins.step_model.sizes import (
    PUBLISHED,
    PUBLISHED_PARAMETERS,
    build_on_meta,
    part_counts,
    step_config,
    unique_parameters,
)


@pytest.fixture(scope="module", params=sorted(PUBLISHED))
def models(request):
    size = request.param
    return size, build_on_meta(size, step=False), build_on_meta(size)


def test_the_stock_model_has_the_published_size(models):
    size, stock, _ = models
    assert unique_parameters(stock) == PUBLISHED_PARAMETERS[size]
    assert all(p.device == torch.device("meta") for p in stock.parameters())


def test_the_step_model_adds_one_vision_tower_and_three_boundary_rows(models):
    size, stock, step = models
    hidden = PUBLISHED[size]["text"]["hidden_size"]
    tower = sum(p.numel() for p in stock.model.visual.parameters())
    assert unique_parameters(step) == unique_parameters(stock) + tower + 3 * hidden


def test_parts_mirror_each_other_and_the_stock_model(models):
    size, stock, step = models
    parts = part_counts(step)
    assert parts["map_encoder"] == parts["view_encoder"] and parts["map_projector"] == parts["view_projector"]
    assert parts["view_encoder"] + parts["view_projector"] == sum(p.numel() for p in stock.model.visual.parameters())
    assert parts["view_projector"] == sum(p.numel() for p in stock.model.visual.merger.parameters())
    assert parts["boundary"] == 3 * PUBLISHED[size]["text"]["hidden_size"]
    stock_llm = sum(p.numel() for p in stock.model.language_model.parameters())
    if not PUBLISHED[size]["tie_word_embeddings"]:
        stock_llm += stock.lm_head.weight.numel()
    assert parts["llm"] == stock_llm


def test_shapes_are_the_published_ones(models):
    size, _, step = models
    text, vision = PUBLISHED[size]["text"], PUBLISHED[size]["vision"]
    assert step.lm_head.weight.shape == (text["vocab_size"], text["hidden_size"])
    assert len(step.model.language_model.layers) == text["num_hidden_layers"]
    assert len(step.model.map_visual.blocks) == vision["depth"]
    assert step.model.map_visual.merger.mlp[-1].out_features == text["hidden_size"]
    assert step.model.step_boundary.weight.shape == (3, text["hidden_size"])


def test_the_added_tokens_fit_in_the_vocabulary_without_a_resize():
    for size in PUBLISHED:
        config = step_config(size)
        ids = [*config.boundary_token_ids, config.map_token_id]
        assert len(set(ids)) == 4 and max(ids) < config.text_config.vocab_size
        assert config.image_token_id not in ids and config.video_token_id not in ids
