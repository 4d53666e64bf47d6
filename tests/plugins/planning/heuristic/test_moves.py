"""Base actions: one way to turn towards a bearing, camera tilts within the limits."""

from __future__ import annotations

import pytest

from step_plugins.planning.heuristic.moves import turn_towards


@pytest.mark.parametrize(
    ("bearing", "left_if_ahead", "action"),
    [(30.0, False, "RotateLeft"), (-30.0, False, "RotateRight"), (0.0, False, "RotateRight"),
     (0.0, True, "RotateLeft"), (-0.1, True, "RotateRight"), (180.0, False, "RotateLeft")],
)
def test_turn_towards_a_bearing(bearing, left_if_ahead, action):
    decision = turn_towards(bearing, left_if_ahead=left_if_ahead)
    assert decision.kind == "base_action" and decision.action == action
