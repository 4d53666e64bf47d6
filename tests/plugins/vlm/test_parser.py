"""The decision parser: examples of every action form, and fuzzing (it must never raise)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from step_plugins.vlm.parser import parse_decision

CATEGORIES = ["Apple", "CounterTop", "Fridge", "DiningTable", "DeskLamp", "SinkBasin"]


@pytest.mark.parametrize(
    ("text", "described"),
    [
        ("Thought: the fridge is left of Marker 3.\nDecision: Marker 5", "marker 5"),
        ("Decision: marker #12", "marker 12"),
        ("Decision: forward", "MoveAhead"),
        ("Answer: move ahead", "MoveAhead"),
        ("Decision: turn left", "RotateLeft"),
        ("Action: right", "RotateRight"),
        ("Decision: pickup the apple", "PickupObject Apple"),
        ("Decision: pick up Apple.", "PickupObject Apple"),
        ("Decision: put the apple in the fridge", "PutObject Fridge"),
        ("Decision: put Apple on counter top", "PutObject CounterTop"),
        ("Decision: open Fridge", "OpenObject Fridge"),
        ("Decision: close fridge", "CloseObject Fridge"),
        ("Decision: toggle_on DeskLamp", "ToggleObjectOn DeskLamp"),
        ("Decision: turn on the desk lamp", "ToggleObjectOn DeskLamp"),
        ("Decision: toggle_off DeskLamp", "ToggleObjectOff DeskLamp"),
        ("Decision: slice Bread", "SliceObject Bread"),
        ("Decision: stop", "stop"),
        ("**Decision:** done", "stop"),
        ("I could take Marker 2, but Marker 7 is nearer the table. So: Marker 7", "marker 7"),
        ("Decision: Marker 3 on the left", "marker 3"),
    ],
)
def test_examples(text, described):
    decision = parse_decision(text, CATEGORIES)
    assert decision.describe() == described
    assert not decision.parse_failed
    assert decision.raw_text == text


def test_reasoning_is_the_text_before_the_decision():
    decision = parse_decision("Thought: the apple is ahead.\nDecision: forward")
    assert decision.reasoning == "the apple is ahead."


def test_the_last_decision_line_wins():
    decision = parse_decision("Decision: left\nThought: no, wait.\nDecision: Marker 4")
    assert decision.describe() == "marker 4"


def test_interactions_complete_the_subgoal():
    assert parse_decision("Decision: open Fridge").completes_subgoal
    assert not parse_decision("Decision: Marker 1").completes_subgoal


@pytest.mark.parametrize("text", ["", "   ", "I am not sure.", "Decision:", "Decision: pickup", "42"])
def test_fallback_is_counted(text):
    decision = parse_decision(text)
    assert decision.parse_failed
    assert decision.kind == "base_action"
    assert decision.action == "RotateLeft"


def test_custom_fallback_and_markers_off():
    decision = parse_decision("Decision: Marker 3", allow_markers=False, fallback_action="RotateRight")
    assert decision.parse_failed and decision.action == "RotateRight"


def test_non_string_input():
    decision = parse_decision(None)
    assert decision.parse_failed and decision.raw_text == "None"


def _well_formed(decision) -> None:
    assert decision.kind in {"marker", "base_action", "interaction", "stop"}
    if decision.kind == "marker":
        assert isinstance(decision.marker_id, int) and decision.marker_id >= 0
    if decision.kind == "base_action":
        assert decision.action in {"MoveAhead", "RotateLeft", "RotateRight"}
    if decision.kind == "interaction":
        assert decision.action.endswith("Object") or decision.action.startswith("ToggleObject")
        assert decision.target
    assert isinstance(decision.reasoning, str) and isinstance(decision.raw_text, str)


@settings(max_examples=400, deadline=None)
@given(st.text())
def test_fuzz_never_raises(text):
    _well_formed(parse_decision(text, CATEGORIES))


ACTIONS = st.sampled_from(
    ["Marker 0", "Marker 17", "forward", "left", "right", "pickup Apple", "put Apple in Fridge",
     "open Fridge", "stop"]
)


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet=st.characters(blacklist_characters="\n:"), max_size=80), ACTIONS)
def test_fuzz_decision_line_is_found_after_noise(noise, action):
    decision = parse_decision(f"Thought: {noise}\nDecision: {action}", CATEGORIES)
    _well_formed(decision)
    assert not decision.parse_failed
    expected = parse_decision(f"Decision: {action}", CATEGORIES)
    assert decision.describe() == expected.describe()
