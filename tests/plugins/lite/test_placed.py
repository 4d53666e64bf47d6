"""Which subgoals fetch another object, and where the agent's own puts left one."""

from __future__ import annotations

import numpy as np

from step_framework.types import (Decision, EpisodeSpec, FailureCode, Observation, PlannerInput, Pose2D, Segmentation,
                                  Subgoal)
from step_plugins.lite.placed import Placed, fetched_category

PUT, WALK, PICKUP = Subgoal("put", "Apple", "Sink"), Subgoal("navigate", "Apple"), Subgoal("pickup", "Apple")
TOGGLE = Subgoal("toggle", "Faucet")


def _input(subgoals: tuple[Subgoal, ...], index: int, *columns: int, held: str | None = None,
           failure: FailureCode | None = None) -> PlannerInput:
    """Apples in view at pixel columns ``columns`` (identity camera at depth 1: world x = u + 1)."""
    ids = np.full((20, 200), -1, dtype=np.int32)
    instances = np.zeros((20, 200), dtype=np.int32)
    for n, u in enumerate(columns, start=1):
        ids[5:8, u:u + 3], instances[5:8, u:u + 3] = 0, n
    episode = EpisodeSpec("e", "pick_two_obj_and_place", "Put two apples in the sink.", subgoals)
    observation = Observation(np.zeros((20, 200, 3), np.uint8), np.ones((20, 200), np.float32), np.eye(3), np.eye(4),
                              Pose2D(0.0, 0.0, 0.0), held_object=held)
    return PlannerInput(instruction=episode.instruction, episode=episode, subgoal=subgoals[index], subgoals=subgoals,
                        subgoal_index=index, observation=observation, failure=failure,
                        history=[Decision(kind="interaction", action="PutObject", target="Sink")],
                        segmentation=Segmentation(ids, ("Apple",), ids < 0, instance_ids=instances))


def test_a_walk_to_an_object_and_its_pickup_right_after_fetch_one_and_a_pickup_after_cleaning_does_not():
    plan = (WALK, PICKUP, PUT, TOGGLE, PICKUP)
    assert [fetched_category(_input(plan, i)) for i in range(len(plan))] == ["Apple", "Apple", None, None, None]


def test_a_put_that_went_fine_leaves_its_object_where_it_is_seen_next():
    placed = Placed()
    placed.acting(_input((PUT,), 0, held="Apple"), "PutObject")
    placed.update(_input((PUT,), 0, 10))
    assert placed.places("Apple") == [(11.0, 6.0)]
    placed.acting(_input((PUT,), 0, held="Apple"), "PutObject")
    placed.update(_input((PUT,), 0, 150, failure=FailureCode.BLOCKED))  # it failed: still held
    placed.acting(_input((PUT,), 0, held=None), "PutObject")
    placed.update(_input((PUT,), 0, 150))  # nothing was held
    placed.acting(_input((PUT,), 0, held="Apple"), "OpenObject")
    placed.update(_input((PUT,), 0, 150))  # not a put
    assert placed.places("Apple") == [(11.0, 6.0)]
    placed.clear()
    assert placed.places("Apple") == []


def test_the_other_instance_is_the_nearest_one_the_agent_did_not_put_down():
    placed = Placed()
    placed.acting(_input((PUT,), 0, held="Apple"), "PutObject")
    placed.update(_input((PUT,), 0, 10))
    assert placed.other(_input((WALK,), 0, 10), "Apple") is None
    other = placed.other(_input((WALK,), 0, 10, 100), "Apple")
    assert other is not None and other.world == (101.0, 6.0) and 100 <= other.pixel[0] <= 102
