"""The vlm task decomposer: list parsing, macro expansion, fallback, and a run on the tiny model."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, Subgoal
from step_framework.vocabulary import OBJECT, Vocabulary
from step_plugins.sapien_env.vocabulary import VOCABULARY
from step_plugins.vlm.decomposer import PRIMITIVES, parse_subgoals


def test_numbered_list():
    text = "Here is the plan:\n1. navigate Apple\n2) pick up the apple\n3. go to the fridge\n4. put apple in fridge"
    assert parse_subgoals(text, VOCABULARY) == [
        Subgoal("navigate", "Apple"),
        Subgoal("pickup", "Apple"),
        Subgoal("navigate", "Fridge"),
        Subgoal("put", "Apple", "Fridge"),
    ]


def test_bullets_and_plain_lines():
    assert parse_subgoals("- navigate DeskLamp\n- turn on desk lamp", VOCABULARY) == [
        Subgoal("navigate", "DeskLamp"), Subgoal("toggle_on", "DeskLamp"),
    ]
    assert parse_subgoals("navigate CounterTop\nslice Bread", VOCABULARY) == [
        Subgoal("navigate", "CounterTop"), Subgoal("slice", "Bread"),
    ]


def test_macros_expand_into_primitives():
    heat = parse_subgoals("1. heat Potato", VOCABULARY)
    assert heat[0] == Subgoal("navigate", "Microwave") and heat[-2] == Subgoal("pickup", "Potato")
    assert len(heat) == 9
    cool = parse_subgoals("1. cool the apple", VOCABULARY)
    assert Subgoal("put", "Apple", "Fridge") in cool and cool[-1] == Subgoal("close", "Fridge")
    clean = parse_subgoals("1. clean Apple", VOCABULARY)
    assert Subgoal("toggle_on", "Faucet") in clean and Subgoal("put", "Apple", "Sink") in clean
    for subgoal in heat + cool + clean:
        assert subgoal.action in PRIMITIVES


def test_macros_follow_the_vocabulary_not_a_table_of_the_decomposer():
    world = Vocabulary(
        ("Floor", "Egg", "Oven", "Bucket"),
        structural={"Floor"},
        expansions={"heat": (Subgoal("navigate", "Oven"), Subgoal("put", OBJECT, "Oven"))},
    )
    assert parse_subgoals("1. heat the egg", world) == [Subgoal("navigate", "Oven"), Subgoal("put", "Egg", "Oven")]
    assert parse_subgoals("1. cool the egg\n2. navigate Bucket", world) == [Subgoal("navigate", "Bucket")]


def test_slice_is_a_primitive_step_not_the_vocabularys_macro():
    assert "slice" in VOCABULARY.expansions  # the sapien world has a knife-fetching slice macro
    assert parse_subgoals("1. slice the bread", VOCABULARY) == [Subgoal("slice", "Bread")]
    bare = Vocabulary(("Floor", "Bread"), structural={"Floor"})
    assert parse_subgoals("1. slice the bread", bare) == [Subgoal("slice", "Bread")]


def test_unparseable_lines_are_skipped():
    assert parse_subgoals("1. dance\n2. put Apple\n3. open Fridge", VOCABULARY) == [Subgoal("open", "Fridge")]
    assert parse_subgoals("", VOCABULARY) == []


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_fuzz_never_raises(text):
    for subgoal in parse_subgoals(text, VOCABULARY):
        assert subgoal.action in PRIMITIVES and subgoal.target


def test_factory_needs_an_environment():
    params = REGISTRY_SPEC.params.model_validate({"backend": "qwen_vl", "qwen_vl": {"model": "unused"}})
    with pytest.raises(UserError, match="needs an environment"):
        REGISTRY_SPEC.build(params, BuildContext(seed=0))


def test_tiny_model_decomposition_falls_back_to_the_instruction(tiny_models, environment_stub):
    spec = REGISTRY_SPEC
    params = spec.params.model_validate(
        {"backend": "qwen_vl", "qwen_vl": {"model": str(tiny_models.qwen_vl)}, "generation": {"max_new_tokens": 16}}
    )
    decomposer = spec.build(params, BuildContext(seed=0, stages={"environment": environment_stub}))
    try:
        episode = EpisodeSpec("e", "pick_and_place_simple", "Put an apple in the fridge.")
        subgoals = decomposer.decompose(episode)
        assert subgoals, "a decomposition is never empty"
        if decomposer.last_parse_failed:
            assert subgoals == [Subgoal("follow_instruction", text=episode.instruction)]
        assert isinstance(decomposer.last_text, str)
    finally:
        decomposer.close()


REGISTRY_SPEC = load_plugins().stages.get("task_decomposer", "vlm")
