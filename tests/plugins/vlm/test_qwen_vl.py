"""The qwen_vl planner on a tiny random Qwen2.5-VL saved to disk and loaded like a real checkpoint."""

from __future__ import annotations

from pathlib import Path

import pydantic
import pytest
import torch

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_plugins.vlm import backends
from step_plugins.vlm.params import PromptParams, QwenVLPlannerParams
from step_plugins.vlm.prompts import build_prompt

REGISTRY = load_plugins().stages


def _planner(path, **params):
    spec = REGISTRY.get("planner", "qwen_vl")
    return spec.build(spec.params.model_validate({"model": str(path), **params}), BuildContext(seed=0))


def test_decide_returns_a_well_formed_decision(tiny_models, make_planner_input):
    planner = _planner(tiny_models.qwen_vl, generation={"max_new_tokens": 12})
    try:
        planner_input = make_planner_input()
        planner.reset(planner_input.episode)
        reply = planner.decide(planner_input)
        inputs = planner.backend.encode(build_prompt(planner_input, PromptParams()))
        assert reply.decision.kind in {"marker", "base_action", "interaction", "stop"}
        assert reply.tokens_in == inputs["input_ids"].shape[1] > 100
        assert 1 <= reply.tokens_out <= 12
        assert reply.latency_ms > 0
        assert isinstance(reply.raw_text, str)
        if reply.parse_failed:
            assert reply.decision.action == "RotateLeft"
    finally:
        planner.close()


def test_both_images_reach_the_vision_tower(tiny_models, make_planner_input):
    import numpy as np

    from step_framework.types import RenderedMap

    planner = _planner(tiny_models.qwen_vl)
    try:
        rendered = RenderedMap(np.zeros((64, 64, 3), np.uint8), [], np.eye(3))
        prompt = build_prompt(make_planner_input(rendered_map=rendered), PromptParams())
        inputs = planner.backend.encode(prompt)
        grids = inputs["image_grid_thw"]
        assert grids.shape == (2, 3)
        image_token = planner.backend.processor.image_token_id
        merged = int((grids.prod(dim=1) // 4).sum())
        assert int((inputs["input_ids"] == image_token).sum()) == merged
        assert inputs["pixel_values"].dtype == torch.float32
    finally:
        planner.close()


def test_greedy_is_deterministic_and_sampling_is_seeded(tiny_models, make_planner_input):
    planner_input = make_planner_input()
    greedy = _planner(tiny_models.qwen_vl, generation={"max_new_tokens": 8})
    sampled = _planner(tiny_models.qwen_vl, generation={"max_new_tokens": 8, "temperature": 1.0, "seed": 5})
    try:
        assert greedy.decide(planner_input).raw_text == greedy.decide(planner_input).raw_text
        sampled.reset(planner_input.episode)
        first = sampled.decide(planner_input).raw_text
        sampled.reset(planner_input.episode)
        assert sampled.decide(planner_input).raw_text == first
    finally:
        greedy.close()
        sampled.close()


def test_dtype_parameter(tiny_models, make_planner_input):
    planner = _planner(tiny_models.qwen_vl, dtype="bfloat16", generation={"max_new_tokens": 4})
    try:
        assert next(planner.backend.model.parameters()).dtype == torch.bfloat16
        assert 1 <= planner.decide(make_planner_input()).tokens_out <= 4
    finally:
        planner.close()


def test_planner_and_decomposer_share_one_model(tiny_models, environment_stub):
    planner = _planner(tiny_models.qwen_vl)
    spec = REGISTRY.get("task_decomposer", "vlm")
    decomposer = spec.build(
        spec.params.model_validate({"backend": "qwen_vl", "qwen_vl": {"model": str(tiny_models.qwen_vl)}}),
        BuildContext(seed=0, stages={"environment": environment_stub}),
    )
    backend = planner.backend
    try:
        assert decomposer.backend is backend
    finally:
        decomposer.close()
        assert backend.model is not None  # the planner still uses it
        planner.close()
    assert backend.model is None
    assert all(shared is not backend for shared, _ in backends._shared.values())


def test_missing_model_is_a_clear_error():
    with pytest.raises(UserError, match=r"needs params\.model"):
        _planner("")


def test_unloadable_path_is_a_clear_error(tmp_path):
    with pytest.raises(UserError, match="cannot load the Qwen2.5-VL checkpoint"):
        _planner(tmp_path / "nothing-here", local_files_only=True)


def test_bad_params_are_rejected():
    with pytest.raises(pydantic.ValidationError):
        QwenVLPlannerParams(device="gpu")
    with pytest.raises(pydantic.ValidationError):
        QwenVLPlannerParams(dtype="float8")


def test_release_file_layout_loads(tiny_models, tmp_path, make_planner_input):
    """Hub releases ship preprocessor_config.json (torchvision class name) and chat_template.json."""
    import json
    import shutil

    from transformers import AutoTokenizer

    src, dst = tiny_models.qwen_vl, tmp_path / "release"
    dst.mkdir()
    for name in ("config.json", "model.safetensors", "generation_config.json"):
        shutil.copy(src / name, dst / name)
    tokenizer = AutoTokenizer.from_pretrained(src)
    tokenizer.chat_template = None
    tokenizer.save_pretrained(dst)
    image_config = json.loads((src / "processor_config.json").read_text())["image_processor"]
    image_config.update(image_processor_type="Qwen2VLImageProcessor", processor_class="Qwen2_5_VLProcessor")
    (dst / "preprocessor_config.json").write_text(json.dumps(image_config))
    (dst / "chat_template.json").write_text(json.dumps({"chat_template": (src / "chat_template.jinja").read_text()}))
    planner = _planner(dst, generation={"max_new_tokens": 4}, local_files_only=True)
    try:
        assert type(planner.backend.processor.image_processor).__name__ == "Qwen2VLImageProcessorPil"
        assert planner.decide(make_planner_input()).tokens_in > 100
    finally:
        planner.close()


def test_decomposer_borrows_the_planners_backend_by_default(tiny_models, environment_stub):
    planner_spec = REGISTRY.get("planner", "qwen_vl")
    planner_params = planner_spec.params.model_validate({"model": str(tiny_models.qwen_vl)})
    context = BuildContext(
        seed=0, stage_types={"planner": "qwen_vl", "task_decomposer": "vlm"},
        stage_params={"planner": planner_params}, stages={"environment": environment_stub},
    )
    spec = REGISTRY.get("task_decomposer", "vlm")
    decomposer = spec.build(spec.params(), context)  # built first: the planner does not exist yet
    planner = planner_spec.build(planner_params, context)
    backend = planner.backend
    try:
        assert decomposer.backend is backend
    finally:
        decomposer.close()
        assert backend.model is not None  # the planner still uses it
        planner.close()
    assert backend.model is None


def test_recipe_decomposer_gets_the_planners_backend_from_the_pool(tiny_models, write_recipe, tmp_path):
    from step_framework.runner import build_stages, close_stages, prepare

    toy = Path(__file__).resolve().parents[2] / "toy" / "toy_plugin.py"
    recipe = write_recipe(
        "name: vlm-shared\n"
        f'plugins: ["{toy}"]\n'
        "environment: {type: toy_grid, params: {episodes: 1, size: 5}}\n"
        "task_decomposer: {type: vlm}\n"
        f"planner: {{type: qwen_vl, params: {{model: '{tiny_models.qwen_vl}'}}}}\n"
        f"run: {{out_dir: '{tmp_path / 'run'}'}}\n"
    )
    plugins, loaded = prepare(recipe)
    stages = build_stages(loaded.recipe, plugins)
    backend = stages.planner.backend
    try:
        assert stages.task_decomposer.backend is backend
        assert stages.task_decomposer.vocabulary == stages.environment.vocabulary()
        assert sum(shared is backend for shared, _ in backends._shared.values()) == 1
    finally:
        close_stages(stages)
    assert backend.model is None  # closed once its last user let go
    assert all(shared is not backend for shared, _ in backends._shared.values())


def test_decomposer_without_a_model_planner_is_a_clear_error(environment_stub):
    context = BuildContext(seed=0, stages={"environment": environment_stub, "planner": object()})
    spec = REGISTRY.get("task_decomposer", "vlm")
    with pytest.raises(UserError, match="needs a qwen_vl or openai planner"):
        spec.build(spec.params(), context)


def test_decomposer_without_a_model_planner_fails_at_build_when_the_recipe_says_so(environment_stub):
    context = BuildContext(seed=0, stage_types={"planner": "heuristic", "task_decomposer": "vlm"},
                           stages={"environment": environment_stub})
    spec = REGISTRY.get("task_decomposer", "vlm")
    with pytest.raises(UserError, match="the recipe's planner is 'heuristic'"):
        spec.build(spec.params(), context)


def test_decomposer_without_an_environment_is_a_clear_error(tiny_models):
    planner_params = REGISTRY.get("planner", "qwen_vl").params.model_validate({"model": str(tiny_models.qwen_vl)})
    context = BuildContext(seed=0, stage_types={"planner": "qwen_vl"}, stage_params={"planner": planner_params})
    spec = REGISTRY.get("task_decomposer", "vlm")
    with pytest.raises(UserError, match="needs an environment"):
        spec.build(spec.params(), context)
