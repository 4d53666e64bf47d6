"""The household-facts record: validation, macro expansion, the lookups stages use."""

from __future__ import annotations

import dataclasses

import pytest

from step_framework.types import Subgoal
from step_framework.vocabulary import OBJECT, Vocabulary

WORKSHOP = Vocabulary(
    categories=("Floor", "Wall", "Crate", "Bench", "Kiln", "Locker"),
    structural=frozenset({"Floor", "Wall"}),
    traversable=frozenset({"Floor"}),
    pickupable=frozenset({"Crate"}),
    receptacles=frozenset({"Bench", "Kiln", "Locker"}),
    openable=frozenset({"Kiln", "Locker"}),
    usual_places={"Crate": ("Locker", "Bench")},
    expansions={"heat": (Subgoal("navigate", "Kiln"), Subgoal("put", OBJECT, "Kiln"), Subgoal("pickup", OBJECT))},
)


def test_a_name_outside_the_categories_is_refused():
    with pytest.raises(ValueError, match="SinkBasin"):
        dataclasses.replace(WORKSHOP, expansions={"clean": (Subgoal("navigate", "SinkBasin"),)})
    with pytest.raises(ValueError, match="Safe"):
        dataclasses.replace(WORKSHOP, openable=frozenset({"Safe"}))


def test_expansions_fill_in_the_object_and_name_their_tools():
    assert WORKSHOP.expand("heat", "Crate") == [Subgoal("navigate", "Kiln"), Subgoal("put", "Crate", "Kiln"),
                                                Subgoal("pickup", "Crate")]
    assert WORKSHOP.expand("cool", "Crate") == []
    assert WORKSHOP.tools("heat") == {"Kiln"} and WORKSHOP.station("heat") == "Kiln"
    assert WORKSHOP.station("cool") is None


def test_lookups():
    assert WORKSHOP.containers_for("Crate") == ["Locker", "Kiln"]  # the usual one first
    assert WORKSHOP.interactable("Crate") and not WORKSHOP.interactable("Wall")
    assert not WORKSHOP.interactable("Spaceship")


def test_the_record_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        WORKSHOP.categories = ()  # type: ignore[misc]
    with pytest.raises(TypeError):
        WORKSHOP.usual_places["Crate"] = ()  # type: ignore[index]


def test_the_public_record_drops_the_held_out_phrases_and_says_nothing_of_them():
    secret = dataclasses.replace(
        WORKSHOP, phrases={"crate": "Crate", "tea chest": "Crate", "oven": "Kiln"},
        plurals={"tea chest": "tea chests", "crate": "crates"}, held_out=frozenset({"tea chest"}),
    )
    public = secret.public()
    assert dict(public.phrases) == {"crate": "Crate", "oven": "Kiln"} and dict(public.plurals) == {"crate": "crates"}
    assert public.held_out == frozenset() and public.public() == public
    assert dataclasses.replace(public, phrases=secret.phrases, plurals=secret.plurals, held_out=secret.held_out) == secret
    assert WORKSHOP.public() is WORKSHOP  # nothing held out: the record itself


def test_a_held_out_phrase_must_be_one_of_the_phrases():
    with pytest.raises(ValueError, match="tea chest"):
        dataclasses.replace(WORKSHOP, held_out=frozenset({"tea chest"}))
