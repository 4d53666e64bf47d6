"""The trajectory fingerprint: equal for equal trajectories, different for one different move."""

from __future__ import annotations

import numpy as np

from step_framework.fingerprint import TrajectoryFingerprint
from step_framework.types import Action, Decision, Observation, Pose2D


def _observation(x: float, success: bool = True) -> Observation:
    return Observation(rgb=np.zeros((2, 2, 3), np.uint8), depth=np.zeros((2, 2), np.float32),
                       intrinsics=np.eye(3), camera_to_world=np.eye(4), pose=Pose2D(x, 0.0, 90.0),
                       last_action_success=success)


def _digest(moves: list[tuple[Action, Observation]], decision: Decision = Decision(kind="marker", marker_id=3)) -> str:
    trace = TrajectoryFingerprint()
    trace.decision(decision)
    for action, observation in moves:
        trace.action(action, observation)
    return trace.hexdigest()


def test_equal_trajectories_have_equal_fingerprints():
    moves = [(Action("MoveAhead"), _observation(0.25)), (Action("RotateLeft"), _observation(0.25))]
    assert _digest(moves) == _digest(list(moves))
    assert len(_digest(moves)) == 32


def test_one_different_move_pose_success_mask_or_decision_changes_it():
    base = [(Action("MoveAhead"), _observation(0.25))]
    mask = np.zeros((2, 2), bool)
    other_mask = mask.copy()
    other_mask[0, 1] = True
    digests = {
        _digest(base),
        _digest([(Action("RotateLeft"), _observation(0.25))]),
        _digest([(Action("MoveAhead"), _observation(0.25 + 1e-12))]),  # exact floats, not rounded ones
        _digest([(Action("MoveAhead"), _observation(0.25, success=False))]),
        _digest(base, Decision(kind="marker", marker_id=4)),
        _digest([(Action("PickupObject", mask=mask), _observation(0.25))]),
        _digest([(Action("PickupObject", mask=other_mask), _observation(0.25))]),
        _digest(base + base),
    }
    assert len(digests) == 8
