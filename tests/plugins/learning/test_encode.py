"""encode_sample and collate: labels only on the assistant turn, images to the right stream."""

from __future__ import annotations

import pytest
import torch

from step_plugins.data.records import Sample
from step_plugins.learning.encode import IGNORE_INDEX, collate, encode_sample, image_kinds

from ..conftest import make_sample


def _unmasked(encoded, tokenizer) -> str:
    labels = encoded["labels"][0]
    return tokenizer.decode(labels[labels != IGNORE_INDEX])


def test_labels_are_the_assistant_turn_only(step_model, step_processor, dataset_dir, stream_a):
    encoded = encode_sample(stream_a, dataset_dir, step_processor, step_model.config)
    answer = stream_a["messages"][-1]["content"]
    assert _unmasked(encoded, step_processor.tokenizer) == answer + "<|im_end|>"
    labels, ids = encoded["labels"][0], encoded["input_ids"][0]
    kept = (labels != IGNORE_INDEX).nonzero().flatten()
    assert torch.equal(kept, torch.arange(int(kept[0]), int(kept[-1]) + 1))  # one contiguous span
    assert torch.equal(labels[kept], ids[kept])
    assert int(kept[-1]) == len(ids) - 2  # only the newline after <|im_end|> follows
    prompt = step_processor.tokenizer.decode(ids[: int(kept[0])])
    assert prompt.endswith("<|im_start|>assistant\n")


def test_stream_a_images_split_into_view_and_map(step_model, step_processor, dataset_dir, stream_a):
    encoded = encode_sample(stream_a, dataset_dir, step_processor, step_model.config)
    merge = step_processor.image_processor.merge_size ** 2
    ids = encoded["input_ids"][0]
    assert encoded["image_grid_thw"].shape == encoded["map_grid_thw"].shape == (1, 3)
    assert int((ids == step_model.config.image_token_id).sum()) == int(encoded["image_grid_thw"].prod()) // merge
    assert int((ids == step_model.config.map_token_id).sum()) == int(encoded["map_grid_thw"].prod()) // merge
    assert encoded["map_pixel_values"].shape[0] == int(encoded["map_grid_thw"].prod())
    for key in ("input_ids", "attention_mask", "labels", "mm_token_type_ids"):
        assert encoded[key].shape == (1, len(ids))


def test_stock_config_keeps_both_images_as_images(tiny_base, dataset_dir, stream_a):
    from transformers import AutoConfig

    from step_plugins.step_model.processor import ImageOnlyQwenVLProcessor

    processor = ImageOnlyQwenVLProcessor.from_pretrained(tiny_base)
    config = AutoConfig.from_pretrained(tiny_base)
    encoded = encode_sample(stream_a, dataset_dir, processor, config)
    assert "map_pixel_values" not in encoded and encoded["image_grid_thw"].shape == (2, 3)
    assert _unmasked(encoded, processor.tokenizer) == stream_a["messages"][-1]["content"] + "<|im_end|>"


def test_stream_b_without_images_and_without_system_turn(step_model, step_processor, dataset_dir):
    sample = make_sample([], "Break the task into subgoals: put an apple in the fridge.",
                         "1. navigate Apple\n2. pickup Apple", system=None)
    encoded = encode_sample(sample, dataset_dir, step_processor, step_model.config)
    assert not {"pixel_values", "map_pixel_values"} & encoded.keys()
    assert _unmasked(encoded, step_processor.tokenizer) == "1. navigate Apple\n2. pickup Apple<|im_end|>"
    with torch.no_grad():
        assert torch.isfinite(step_model(**encoded).loss)


def test_image_kinds_come_from_the_roles_the_sample_records():
    named = make_sample(["a.png", "b.png", "c.png"], "Which way?", "90")
    sample = Sample.from_dict({**named, "image_roles": ["map", "view", "north_map"]})
    assert image_kinds(sample) == ["map", "image", "map"]


def test_a_step_cot_1_sample_without_roles_is_read_by_its_file_names():
    old = Sample.from_dict(make_sample(["t0001-g00-view.png", "t0001-g00-map.png", "t0001-g00-north.png"], "?", "."))
    assert old.image_roles is None and image_kinds(old) == ["image", "map", "map"]
    with pytest.raises(ValueError, match="no image_roles"):
        image_kinds(Sample.from_dict(make_sample(["picture.png"], "?", ".")))


def test_tag_count_must_match_the_images(step_model, step_processor, dataset_dir, stream_a):
    bad = dict(stream_a, images=stream_a["images"][:1])
    with pytest.raises(ValueError, match="2 <image> tags for 1 images"):
        encode_sample(bad, dataset_dir, step_processor, step_model.config)


def test_collate_pads_on_the_right_and_matches_single_losses(step_model, step_processor, dataset_dir, stream_a):
    short = make_sample(["t0001-g00-north.png"], "Which way?", "90")
    items = [encode_sample(s, dataset_dir, step_processor, step_model.config) for s in (stream_a, short)]
    pad = step_processor.tokenizer.pad_token_id
    batch = collate(items, pad_token_id=pad)
    n0, n1 = (item["input_ids"].shape[1] for item in items)
    assert batch["input_ids"].shape == (2, max(n0, n1))
    assert batch["attention_mask"][1].tolist() == [1] * n1 + [0] * (n0 - n1)
    assert (batch["labels"][1, n1:] == IGNORE_INDEX).all() and (batch["input_ids"][1, n1:] == pad).all()
    assert batch["map_grid_thw"].shape == (2, 3) and batch["image_grid_thw"].shape == (1, 3)
    with torch.no_grad():
        logits = step_model(**batch).logits
        for row, item in enumerate(items):
            alone = step_model(**item).logits[0]
            n = item["input_ids"].shape[1]
            assert torch.allclose(logits[row, :n], alone, atol=1e-4)
