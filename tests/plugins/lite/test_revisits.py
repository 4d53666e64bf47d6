"""The decisions taken from each state of a subgoal."""

from __future__ import annotations

import dataclasses

import numpy as np

from step_framework.types import Decision, EpisodeSpec, Observation, PlannerInput, Pose2D, Subgoal
from step_plugins.lite.revisits import Revisits, state_of


def _input(x: float = 1.0, heading: float = 90.0, pitch: float = 30.0, held: str | None = None,
           subgoal_index: int = 0) -> PlannerInput:
    subgoal = Subgoal("navigate", "Bowl")
    episode = EpisodeSpec("e", "pick_and_place_simple", "Put a bowl in the sink.", (subgoal, subgoal))
    observation = Observation(np.zeros((4, 4, 3), np.uint8), np.ones((4, 4), np.float32), np.eye(3), np.eye(4),
                              Pose2D(x, 2.0, heading), held_object=held, camera_pitch_deg=pitch)
    return PlannerInput(instruction=episode.instruction, episode=episode, subgoal=subgoal, subgoals=(subgoal, subgoal),
                        subgoal_index=subgoal_index, observation=observation)


def test_a_state_is_the_pose_the_heading_the_pitch_and_what_is_held():
    assert state_of(_input()) == (1.0, 2.0, 90, 30, None)
    assert state_of(_input(x=1.0000001, heading=450.0)) == state_of(_input())
    others = {state_of(_input(x=1.25)), state_of(_input(heading=180.0)), state_of(_input(pitch=0.0)),
              state_of(_input(held="Bowl"))}
    assert len(others) == 4 and state_of(_input()) not in others


def test_decisions_are_kept_per_state_and_forgotten_at_a_new_subgoal():
    revisits = Revisits()
    left, marker = Decision(kind="base_action", action="RotateLeft"), Decision(kind="marker", marker_id=3)
    revisits.record(_input(), left)
    revisits.record(_input(), marker)
    revisits.record(_input(heading=180.0), left)
    assert revisits.taken_here(_input()) == {left, marker}
    assert revisits.taken_here(_input(heading=180.0)) == {left}
    assert revisits.taken_here(_input(x=3.0)) == set()
    assert revisits.taken_here(_input(subgoal_index=1)) == set()
    assert revisits.taken_here(_input()) == set()  # the first subgoal's record went with it
    revisits.record(_input(subgoal_index=1), left)
    revisits.clear()
    assert revisits.taken_here(_input(subgoal_index=1)) == set()
    assert dataclasses.is_dataclass(left)
