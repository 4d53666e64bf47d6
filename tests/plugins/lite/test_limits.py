"""Moves the planner can tell will fail: a look past the camera's limit, a step into something."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from step_framework.types import (
    Decision,
    EpisodeSpec,
    FailureCode,
    Observation,
    PlannerInput,
    Pose2D,
    Segmentation,
    Subgoal,
)
from step_plugins.lite.features import CHOICES
from step_plugins.lite.limits import PitchLimits, blocked_ahead
from step_plugins.lite.model import LiteConfig, StepLite
from step_plugins.lite.params import StepLiteParams
from step_plugins.lite.planner import StepLitePlanner

LOOK_DOWN = Decision(kind="base_action", action="LookDown")


def _input(x: float = 1.0, pitch: float = 60.0, depth_m: float = 2.0, history: tuple[Decision, ...] = (),
           failure: FailureCode | None = None, floor_rows: int = 0) -> PlannerInput:
    """An agent at (x, 2) looking at ``pitch``; the view's depth is ``depth_m`` everywhere and its
    bottom ``floor_rows`` rows are floor."""
    subgoal = Subgoal("navigate", "Bowl")
    episode = EpisodeSpec("e", "pick_and_place_simple", "Put a bowl in the sink.", (subgoal,))
    view = np.zeros((240, 320, 3), np.uint8)
    depth = np.full((240, 320), depth_m, np.float32)
    ids = np.full((240, 320), 1, np.int32)
    ids[240 - floor_rows:, :] = 0
    observation = Observation(view, depth, np.eye(3), np.eye(4), Pose2D(x, 2.0, 90.0), camera_pitch_deg=pitch)
    return PlannerInput(instruction=episode.instruction, episode=episode, subgoal=subgoal, subgoals=(subgoal,),
                        observation=observation, segmentation=Segmentation(ids, ("Floor", "Wall"), ids == 0),
                        history=history, failure=failure)


def test_a_look_that_failed_at_the_limit_is_ruled_out_at_that_pitch_only():
    limits = PitchLimits()
    limits.update(_input(pitch=60.0, history=(LOOK_DOWN,), failure=FailureCode.BLOCKED))  # another failure
    limits.update(_input(pitch=45.0, history=(LOOK_DOWN,)))  # a look that worked
    assert limits.ruled_out(_input(pitch=60.0)) == [] and limits.ruled_out(_input(pitch=45.0)) == []
    limits.update(_input(pitch=60.0, history=(LOOK_DOWN,), failure=FailureCode.PITCH_LIMIT))
    assert limits.ruled_out(_input(x=4.0, pitch=60.0)) == ["LookDown"]  # wherever the agent stands
    assert limits.ruled_out(_input(pitch=45.0)) == []
    limits.clear()
    assert limits.ruled_out(_input(pitch=60.0)) == []


def test_something_in_the_way_nearer_than_the_clear_distance_blocks_a_step():
    assert blocked_ahead(_input(pitch=0.0, depth_m=0.3), 0.5)
    assert not blocked_ahead(_input(pitch=0.0, depth_m=2.0), 0.5)
    assert not blocked_ahead(_input(pitch=0.0, depth_m=0.3, floor_rows=240), 0.5)  # only floor: nothing in the way


def _wanting(*choices: str, **params) -> StepLitePlanner:
    """A tiny network that wants ``choices``, the first most."""
    torch.manual_seed(0)
    model = StepLite(LiteConfig(categories=["Bowl"], width=8, hidden=16)).eval()
    with torch.no_grad():
        model.kind.weight.zero_()
        model.kind.bias.zero_()
        for rank, choice in enumerate(choices):
            model.kind.bias[CHOICES.index(choice)] = 50.0 - 10 * rank
    return StepLitePlanner(model, StepLiteParams(**params))


@pytest.mark.parametrize("on", [True, False])
def test_the_planner_does_not_look_again_past_a_limit_it_met(on):
    planner = _wanting("LookDown", "RotateLeft", remember_pitch_limits=on)
    assert planner.decide(_input(pitch=45.0)).decision == LOOK_DOWN
    failed = planner.decide(_input(pitch=60.0, history=(LOOK_DOWN,), failure=FailureCode.PITCH_LIMIT))
    assert failed.decision.action == "RotateLeft"  # avoid_failed, either way
    elsewhere = planner.decide(_input(x=3.0, pitch=60.0, history=(LOOK_DOWN, failed.decision)))
    assert elsewhere.decision.action == ("RotateLeft" if on else "LookDown")
    assert ("it would fail" in elsewhere.reasoning) is on


@pytest.mark.parametrize(("clear_m", "depth_m", "expected"),
                         [(None, 0.3, "MoveAhead"), (0.5, 0.3, "RotateRight"), (0.5, 2.0, "MoveAhead")])
def test_with_move_clear_m_the_planner_does_not_step_into_what_it_sees(clear_m, depth_m, expected):
    planner = _wanting("MoveAhead", "RotateRight", move_clear_m=clear_m)
    assert planner.decide(_input(pitch=0.0, depth_m=depth_m)).decision.action == expected


def test_the_limits_are_forgotten_with_the_episode():
    planner = _wanting("LookDown", "RotateLeft", remember_pitch_limits=True)
    planner.decide(_input(pitch=60.0, history=(LOOK_DOWN,), failure=FailureCode.PITCH_LIMIT))
    planner.reset(dataclasses.replace(EpisodeSpec("e2", "pick_and_place_simple", "Put a bowl in the sink.").public()))
    assert planner.decide(_input(x=3.0, pitch=60.0)).decision == LOOK_DOWN
