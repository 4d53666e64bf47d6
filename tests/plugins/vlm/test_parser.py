"""The decision parser: examples of every action form, and fuzzing (it must never raise)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from step_framework.types import SUBGOAL_INTERACTIONS, BaseAction, PlannerReply, Subgoal, ends_subgoal
from step_plugins.vlm.parser import parse_decision

CATEGORIES = ["Apple", "CounterTop", "Fridge", "DiningTable", "DeskLamp", "Sink"]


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
    reply = parse_decision(text, CATEGORIES)
    assert isinstance(reply, PlannerReply)
    assert reply.decision.describe() == described
    assert not reply.parse_failed
    assert reply.raw_text == text
    assert (reply.tokens_in, reply.tokens_out, reply.latency_ms) == (0, 0, None)  # the caller adds costs


def test_reasoning_is_the_text_before_the_decision():
    reply = parse_decision("Thought: the apple is ahead.\nDecision: forward")
    assert reply.reasoning == "the apple is ahead."


def test_the_last_decision_line_wins():
    reply = parse_decision("Decision: left\nThought: no, wait.\nDecision: Marker 4")
    assert reply.decision.describe() == "marker 4"
    assert reply.reasoning == "Decision: left\nThought: no, wait."


SUBGOAL_WORDS = {
    "pickup": ("pick up the apple", Subgoal("pickup", "Apple")),
    "put": ("put the apple in the fridge", Subgoal("put", "Apple", "Fridge")),
    "open": ("open Fridge", Subgoal("open", "Fridge")),
    "close": ("close the fridge", Subgoal("close", "Fridge")),
    "toggle_on": ("turn on the desk lamp", Subgoal("toggle_on", "DeskLamp")),
    "toggle_off": ("toggle_off DeskLamp", Subgoal("toggle_off", "DeskLamp")),
    "slice": ("slice the apple", Subgoal("slice", "Apple")),
}


def test_every_subgoal_interaction_has_words():
    assert set(SUBGOAL_WORDS) == set(SUBGOAL_INTERACTIONS)


@pytest.mark.parametrize("action", sorted(SUBGOAL_INTERACTIONS))
def test_the_subgoals_own_interaction_ends_it_once_it_succeeds(action):
    words, subgoal = SUBGOAL_WORDS[action]
    decision = parse_decision(f"Decision: {words}", CATEGORIES).decision
    assert decision.kind == "interaction" and decision.action == SUBGOAL_INTERACTIONS[action]
    assert decision.target == (subgoal.receptacle or subgoal.target)
    assert ends_subgoal(subgoal, decision, succeeded=True)
    assert not ends_subgoal(subgoal, decision, succeeded=False)
    assert not ends_subgoal(Subgoal("navigate", subgoal.target), decision, succeeded=True)


def test_only_stop_ends_a_subgoal_without_an_interaction():
    navigate = Subgoal("navigate", "Fridge")
    assert ends_subgoal(navigate, parse_decision("Decision: done").decision, succeeded=False)
    for text in ("Decision: Marker 1", "Decision: forward", "Decision: open Fridge", "gibberish"):
        assert not ends_subgoal(navigate, parse_decision(text, CATEGORIES).decision, succeeded=True)
    opening = parse_decision("Decision: open Fridge", CATEGORIES).decision
    assert not ends_subgoal(Subgoal("close", "Fridge"), opening, succeeded=True)


@pytest.mark.parametrize("text", ["", "   ", "I am not sure.", "Decision:", "Decision: pickup", "42"])
def test_fallback_is_counted(text):
    reply = parse_decision(text)
    assert reply.parse_failed
    assert reply.decision.kind == "base_action"
    assert reply.decision.action == "RotateLeft"
    assert reply.reasoning == text.strip() and reply.raw_text == text


def test_custom_fallback_and_markers_off():
    reply = parse_decision("Decision: Marker 3", allow_markers=False, fallback_action="RotateRight")
    assert reply.parse_failed and reply.decision.action == "RotateRight"


def test_non_string_input():
    reply = parse_decision(None)
    assert reply.parse_failed and reply.raw_text == "None"


def _well_formed(reply) -> None:
    assert isinstance(reply, PlannerReply)
    decision = reply.decision
    assert decision.kind in {"marker", "base_action", "interaction", "stop"}
    if decision.kind == "marker":
        assert isinstance(decision.marker_id, int) and decision.marker_id >= 0
    if decision.kind == "base_action":
        assert decision.action in {a.value for a in BaseAction}  # look up/down included
    if decision.kind == "interaction":
        assert decision.action.endswith("Object") or decision.action.startswith("ToggleObject")
        assert decision.target
    assert isinstance(reply.reasoning, str) and isinstance(reply.raw_text, str)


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
    reply = parse_decision(f"Thought: {noise}\nDecision: {action}", CATEGORIES)
    _well_formed(reply)
    assert not reply.parse_failed
    expected = parse_decision(f"Decision: {action}", CATEGORIES)
    assert reply.decision == expected.decision


def test_navigate_is_read_only_when_allowed_and_reads_back_what_format_decision_writes():
    from step_framework.types import Decision
    from step_plugins.vlm.prompts import format_decision

    walk = Decision(kind="navigate", target="CounterTop")
    text = f"Thought: no apple in sight.\nDecision: {format_decision(walk)}"
    assert parse_decision(text, CATEGORIES, allow_navigate=True).decision == walk
    assert parse_decision("Decision: navigate to the counter top", CATEGORIES, allow_navigate=True).decision == walk
    refused = parse_decision(text, CATEGORIES)  # the prompts do not offer it: as before it was known
    assert refused.parse_failed and refused.decision.describe() == "RotateLeft"
    assert parse_decision("Decision: navigate to the left", CATEGORIES).decision.describe() == "RotateLeft"
    assert not parse_decision("Decision: navigate to the left", CATEGORIES).parse_failed
