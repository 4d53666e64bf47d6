"""Core records: one serialisation, one rule for ending a subgoal, replies apart from decisions."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from step_framework.types import (
    Action,
    Decision,
    EpisodeResult,
    EpisodeSpec,
    FailureCode,
    Observation,
    PlannerInput,
    PlannerReply,
    Pose2D,
    SemanticMap,
    Subgoal,
    ends_subgoal,
)


@pytest.mark.parametrize(
    "record",
    [
        Pose2D(1.0, 2.0, 90.0),
        Subgoal("put", "Apple", "Fridge", "put the apple in the fridge"),
        EpisodeSpec("e", "objectnav", "find a mug", (Subgoal("navigate", "Mug"),), 12, 3.5, 7, {"k": [1, 2]}),
        Decision("interaction", action="PickupObject", target="Mug", target_pixel=(3, 4)),
        PlannerReply(Decision("marker", marker_id=5), reasoning="it is ahead", raw_text="...", tokens_in=10,
                     latency_ms=2.5),
        EpisodeResult("e", "objectnav", success=True, steps=4, extra={"note": "x"}),
    ],
)
def test_every_record_round_trips_through_json(record):
    data = json.loads(json.dumps(record.to_dict()))
    assert type(record).from_dict(data) == record


def test_arrays_are_not_serialised():
    action = Action("PickupObject", object_id=3, mask=np.ones((2, 2), bool))
    assert action.to_dict() == {"name": "PickupObject", "object_id": 3}


def test_decisions_and_replies_are_frozen():
    reply = PlannerReply(Decision("stop"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        reply.latency_ms = 3.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        reply.decision.kind = "marker"  # type: ignore[misc]


def test_a_subgoal_ends_on_stop_or_on_its_own_interaction_succeeding():
    pickup = Subgoal("pickup", "Apple")
    take = Decision("interaction", action="PickupObject", target="Apple")
    assert ends_subgoal(pickup, Decision("stop"), succeeded=True)
    assert ends_subgoal(pickup, take, succeeded=True)
    assert not ends_subgoal(pickup, take, succeeded=False)
    assert not ends_subgoal(Subgoal("put", "Apple", "Fridge"), Decision("interaction", action="OpenObject"), True)
    assert not ends_subgoal(Subgoal("navigate", "Apple"), Decision("navigate", target="Apple"), True)
    assert not ends_subgoal(None, take, True)


def test_failure_codes_are_strings_for_json():
    assert json.dumps(FailureCode.NO_ROOM) == '"no_room"'


def test_a_put_aims_at_its_receptacle_and_every_other_subgoal_at_its_target():
    assert Subgoal("put", "Apple", "Fridge").aimed_at == "Fridge"
    assert Subgoal("put", "Knife").aimed_at == "Knife"  # put down wherever: no receptacle named
    assert Subgoal("pickup", "Apple").aimed_at == "Apple"
    assert Subgoal("open", "Fridge", "Apple").aimed_at == "Fridge"
    assert Subgoal("follow_instruction").aimed_at is None
    assert "aimed_at" not in Subgoal("put", "Apple", "Fridge").to_dict()


def test_the_planner_input_counts_the_subgoals_after_the_current_one():
    plan = (Subgoal("navigate", "Bowl"), Subgoal("pickup", "Bowl"))
    episode = EpisodeSpec("e", "pick_and_place_simple", "Take a bowl.", plan)
    observation = Observation(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4), np.float32), np.eye(3), np.eye(4),
                              Pose2D(0, 0, 0))
    first = PlannerInput("Take a bowl.", observation, episode.public(), subgoal=plan[0], subgoals=plan)
    assert first.subgoals_left == 1
    assert dataclasses.replace(first, subgoal=plan[1], subgoal_index=1).subgoals_left == 0
    assert dataclasses.replace(first, subgoal=None).subgoals_left is None


def test_a_grid_stamp_matches_only_the_same_grid_at_the_same_revision():
    def semantic_map(revision):
        return SemanticMap(np.zeros((3, 4, 4), np.uint8), ("Apple",), 0.05, (0.0, 0.0), Pose2D(0.0, 0.0, 0.0),
                           revision=revision)

    m = semantic_map(0)
    stamp = m.stamp()
    assert stamp is not None and stamp.matches(m)
    moved = dataclasses.replace(m, agent_pose=Pose2D(1.0, 0.0, 0.0))  # the same grid object
    assert stamp.matches(moved)
    m.revision = 1
    assert not stamp.matches(m)
    assert not stamp.matches(semantic_map(0))  # another grid with the same revision number
    assert semantic_map(None).stamp() is None
