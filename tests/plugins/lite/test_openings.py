"""What the agent's own openings and closings showed of the containers near it."""

from __future__ import annotations

import numpy as np

from step_framework.types import Decision, EpisodeSpec, FailureCode, Observation, PlannerInput, Pose2D, Subgoal
from step_plugins.lite.openings import Openings


def _input(x: float = 1.0, history: tuple[Decision, ...] = (), failure: FailureCode | None = None) -> PlannerInput:
    subgoal = Subgoal("navigate", "Apple")
    episode = EpisodeSpec("e", "pick_and_place_simple", "Put an apple in the sink.", (subgoal,))
    observation = Observation(np.zeros((4, 4, 3), np.uint8), np.ones((4, 4), np.float32), np.eye(3), np.eye(4),
                              Pose2D(x, 2.0, 90.0))
    return PlannerInput(instruction=episode.instruction, episode=episode, subgoal=subgoal, subgoals=(subgoal,),
                        observation=observation, history=list(history), failure=failure)


OPEN = Decision(kind="interaction", action="OpenObject", target="Fridge")
CLOSE = Decision(kind="interaction", action="CloseObject", target="Fridge")


def _act(openings: Openings, decision: Decision, failure: FailureCode | None, x: float = 1.0) -> None:
    openings.acting(_input(x), decision.action, decision.target)
    openings.update(_input(x, (decision,), failure))


def test_an_opening_that_worked_or_was_not_needed_shows_the_container_open():
    openings = Openings()
    assert openings.states_near(_input()).get("Fridge") is None
    _act(openings, OPEN, None)
    assert openings.states_near(_input()).get("Fridge") is True
    _act(openings, CLOSE, None)
    assert openings.states_near(_input()).get("Fridge") is False
    _act(openings, OPEN, FailureCode.ALREADY)  # it was open already
    assert openings.states_near(_input()).get("Fridge") is True


def test_a_failure_for_another_reason_shows_nothing_and_a_container_elsewhere_is_another():
    openings = Openings()
    _act(openings, OPEN, FailureCode.OUT_OF_REACH)
    assert openings.states_near(_input()).get("Fridge") is None
    _act(openings, OPEN, None)
    assert openings.states_near(_input(x=4.0)).get("Fridge") is None  # 3 m away: another fridge, maybe
    assert openings.states_near(_input()).get("Cabinet") is None
    _act(openings, CLOSE, None, x=4.0)
    assert openings.states_near(_input()) == {"Fridge": True}
    assert openings.states_near(_input(x=4.0)) == {"Fridge": False}
    openings.acting(_input(), "PickupObject", "Apple")  # only openings and closings count
    openings.update(_input(history=(Decision(kind="interaction", action="PickupObject", target="Apple"),)))
    assert openings.states_near(_input()).get("Apple") is None
    openings.clear()
    assert openings.states_near(_input()).get("Fridge") is None
