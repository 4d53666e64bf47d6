"""The qwen_vl planner on a tiny STEP checkpoint, through the real load and generate path."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, Observation, PlannerInput, Pose2D, RenderedMap, Subgoal
from step_plugins.vlm.prompts import PromptParams, build_prompt

REGISTRY = load_plugins().stages


def _planner(path, **params):
    spec = REGISTRY.get("planner", "qwen_vl")
    return spec.build(spec.params.model_validate({"model": str(path), **params}), BuildContext(seed=0))


def _planner_input(with_map: bool = True) -> PlannerInput:
    rng = np.random.default_rng(0)
    episode = EpisodeSpec("ep-0", "pick_and_place_simple", "Put an apple in the fridge.",
                          subgoals=(Subgoal("navigate", "Apple"),), seed=1)
    observation = Observation(
        rgb=rng.integers(0, 256, (120, 160, 3), dtype=np.uint8), depth=np.full((120, 160), 2.0, np.float32),
        intrinsics=np.array([[80.0, 0, 80], [0, 80.0, 60], [0, 0, 1]]), camera_to_world=np.eye(4),
        pose=Pose2D(0.0, 0.0, 0.0),
    )
    rendered = RenderedMap(rng.integers(0, 256, (64, 64, 3), dtype=np.uint8), [], np.eye(3)) if with_map else None
    return PlannerInput(instruction=episode.instruction, observation=observation, episode=episode,
                        subgoal=episode.subgoals[0], subgoals=episode.subgoals, rendered_map=rendered)


@pytest.fixture(scope="module")
def scripted_step(tmp_path_factory):
    from step_plugins.step_model.tiny import build_tiny_step

    return build_tiny_step(tmp_path_factory.mktemp("scripted") / "step", answer="Decision: forward")


def test_planner_loads_a_step_checkpoint_and_sends_the_map_through_the_map_stream(tiny_step):
    from step_plugins.step_model.model import StepQwenVLForConditionalGeneration

    planner = _planner(tiny_step, generation={"max_new_tokens": 6})
    try:
        backend = planner.backend
        assert backend.step and isinstance(backend.model, StepQwenVLForConditionalGeneration)
        planner_input = _planner_input()
        inputs = backend.encode(build_prompt(planner_input, PromptParams()))
        config = backend.model.config
        assert inputs["image_grid_thw"].shape == (1, 3) and inputs["map_grid_thw"].shape == (1, 3)
        merge = backend.processor.image_processor.merge_size ** 2
        assert int((inputs["input_ids"] == config.map_token_id).sum()) == int(inputs["map_grid_thw"].prod()) // merge
        assert all(int((inputs["input_ids"] == t).sum()) == 1 for t in config.boundary_token_ids)
        reply = planner.decide(planner_input)
        assert reply.tokens_in == inputs["input_ids"].shape[1]
        assert 1 <= reply.tokens_out <= 6
    finally:
        planner.close()


def test_without_a_map_no_map_stream_is_used(tiny_step):
    planner = _planner(tiny_step, generation={"max_new_tokens": 3})
    try:
        inputs = planner.backend.encode(build_prompt(_planner_input(with_map=False), PromptParams()))
        assert "map_pixel_values" not in inputs and inputs["image_grid_thw"].shape == (1, 3)
        assert 1 <= planner.decide(_planner_input(with_map=False)).tokens_out <= 3
    finally:
        planner.close()


def test_scripted_step_checkpoint_answers_through_generate(scripted_step):
    planner = _planner(scripted_step, generation={"max_new_tokens": 12}, dtype="bfloat16")
    try:
        assert next(planner.backend.model.parameters()).dtype == torch.bfloat16
        reply = planner.decide(_planner_input())
        assert reply.raw_text.strip() == "Decision: forward"
        assert reply.decision.kind == "base_action" and not reply.parse_failed
    finally:
        planner.close()


def test_text_only_prompts_work_on_a_step_checkpoint(tiny_step):
    """The decomposer sends text-only prompts to the planner's backend."""
    from step_plugins.vlm.params import GenerationParams
    from step_plugins.vlm.prompts import text_prompt

    planner = _planner(tiny_step)
    try:
        prompt = text_prompt("You break tasks into subgoals.", "Put an apple in the fridge.")
        inputs = planner.backend.encode(prompt)
        assert not {"pixel_values", "map_pixel_values"} & set(inputs)
        assert int((inputs["input_ids"] == planner.backend.model.config.boundary_token_ids[0]).sum()) == 1
        completion = planner.backend.complete(prompt, GenerationParams(max_new_tokens=4), seed=0)
        assert 1 <= completion.tokens_out <= 4
    finally:
        planner.close()


def test_training_inputs_equal_what_the_planner_sends(tiny_step, tmp_path):
    """A canonical sample made from a planner prompt (as the data engine makes it) encodes to the
    prompt the planner sends, then the answer: training and inference see the same tokens and pixels."""
    from step_plugins.data.records import user_content
    from step_plugins.data.samples import save_png
    from step_plugins.learning.encode import IGNORE_INDEX, encode_sample

    planner = _planner(tiny_step)
    try:
        prompt = build_prompt(_planner_input(), PromptParams())
        for name, image in (("view", prompt.view_image), ("map", prompt.map_image)):
            save_png(tmp_path / f"images/ep-0/t0000-g00-{name}.png", image)
        user_text = next(p["text"] for p in prompt.messages[1]["content"] if p["type"] == "text")
        sample = {
            "id": "s", "stream": "A", "type": "action", "episode_id": "ep-0", "scene_id": "x", "task_type": "t",
            "step": 0, "subgoal_index": 0, "images": [f"images/ep-0/t0000-g00-{n}.png" for n in ("view", "map")],
            "messages": [{"role": "system", "content": prompt.messages[0]["content"][0]["text"]},
                         {"role": "user", "content": user_content(user_text, 2)},
                         {"role": "assistant", "content": "Thought: go.\nDecision: forward"}],
        }
        backend = planner.backend
        trained = encode_sample(sample, tmp_path, backend.processor, backend.model.config)
        sent = backend.encode(prompt)
        start = int((trained["labels"][0] != IGNORE_INDEX).nonzero()[0, 0])
        assert torch.equal(trained["input_ids"][0, :start], sent["input_ids"][0])
        for key in ("pixel_values", "image_grid_thw", "map_pixel_values", "map_grid_thw"):
            assert torch.equal(trained[key], sent[key]), key
    finally:
        planner.close()
