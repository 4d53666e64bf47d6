"""Planner prompts: what each ablation switch puts in (images, text, answer format)."""

from __future__ import annotations

import numpy as np

from step_framework.types import Decision, RenderedMap
from step_plugins.vlm.params import PromptParams
from step_plugins.vlm.prompts import build_prompt, downscale, system_prompt, text_prompt


def _with_map(make_planner_input, **overrides):
    rendered = RenderedMap(image=np.full((90, 90, 3), 200, np.uint8), labels=[], world_to_pixel=np.eye(3))
    return make_planner_input(rendered_map=rendered, **overrides)


def _system(prompt) -> str:
    return prompt.messages[0]["content"][0]["text"]


def _user_text(prompt) -> str:
    return prompt.messages[1]["content"][-1]["text"]


def test_full_prompt_has_view_map_markers_and_cot(make_planner_input):
    planner_input = _with_map(make_planner_input)
    prompt = build_prompt(planner_input, PromptParams())
    images = prompt.images()
    assert len(images) == 2
    assert np.array_equal(images[0], planner_input.prompted_view)
    assert images[1].shape == (90, 90, 3)
    assert prompt.view_image is images[0] and prompt.map_image is images[1]
    assert "Marker N" in _system(prompt) and "Thought:" in _system(prompt)
    text = _user_text(prompt)
    assert "Instruction: Put an apple in the fridge." in text
    assert "Current subgoal (1/2): navigate Apple" in text
    assert "Visible markers: 0, 1, 2" in text
    assert "Image 2 is the semantic map." in text


def test_no_markers_shows_the_raw_view_and_drops_marker_actions(make_planner_input):
    planner_input = _with_map(make_planner_input)
    prompt = build_prompt(planner_input, PromptParams(use_markers=False))
    assert np.array_equal(prompt.images()[0], planner_input.observation.rgb)
    assert "Marker" not in _system(prompt)
    assert "Visible markers" not in _user_text(prompt)
    assert prompt.meta["markers_shown"] is False


def test_no_map_no_rgb_is_text_only(make_planner_input):
    prompt = build_prompt(_with_map(make_planner_input), PromptParams(use_map=False, use_rgb=False))
    assert prompt.images() == []
    assert "semantic map" not in _user_text(prompt)
    assert "text description of the task only" in _system(prompt)


def test_missing_inputs_fall_back_gracefully(make_planner_input):
    prompt = build_prompt(make_planner_input(markers=False), PromptParams())
    assert len(prompt.images()) == 1  # raw view; no renderer -> no map
    assert "Marker N" not in _system(prompt)


def test_cot_switch_changes_the_answer_format():
    assert "Thought:" in system_prompt(PromptParams(use_cot=True))
    no_cot = system_prompt(PromptParams(use_cot=False))
    assert "Thought:" not in no_cot and "Decision: <one action>" in no_cot


def test_history_and_feedback_are_listed(make_planner_input):
    history = [Decision(kind="marker", marker_id=i) for i in range(10)]
    prompt = build_prompt(
        make_planner_input(history=history, feedback="marker 9 is not on the current view"),
        PromptParams(history_length=3),
    )
    text = _user_text(prompt)
    assert "8. marker 7" in text and "10. marker 9" in text and "7. marker 6" not in text
    assert "Feedback on the last action: marker 9 is not on the current view" in text


def test_images_are_downscaled(make_planner_input):
    big = np.zeros((480, 960, 3), np.uint8)
    assert downscale(big, 320).shape == (160, 320, 3)
    assert downscale(big, 2000).shape == big.shape
    prompt = build_prompt(make_planner_input(), PromptParams(max_image_side=80))
    assert max(prompt.images()[0].shape[:2]) == 80


def test_text_prompt():
    prompt = text_prompt("sys", "user")
    assert prompt.images() == [] and prompt.text() == "sys\nuser"


def test_tiny_images_are_enlarged_to_one_patch():
    assert downscale(np.zeros((4, 6, 3), np.uint8), 640).shape == (28, 42, 3)
