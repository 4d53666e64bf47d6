"""Looking for an unknown target: a scan in place, then markers towards unexplored space."""

from __future__ import annotations

from step_framework.types import Subgoal
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams
from step_plugins.sapien_env.vocabulary import VOCABULARY


def test_unknown_target_looks_around_then_explores_with_markers(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=2), VOCABULARY)
    inp = make_input(markers((0.5, 0.0), (2.0, 0.5)), None, Subgoal("navigate", "Apple"))
    kinds = [planner.decide(inp).decision.describe() for _ in range(3)]
    assert kinds[:2] == ["RotateLeft", "RotateLeft"]
    assert kinds[2].startswith("marker")
    assert "neither in view nor on the map" in planner.decide(inp).reasoning


def test_exploring_prefers_markers_not_walked_to_before(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=0), VOCABULARY)
    inp = make_input(markers((0.5, 0.0), (2.0, 0.5)), None, Subgoal("navigate", "Apple"))
    first = planner.decide(inp).decision
    second = planner.decide(inp).decision
    assert first.kind == second.kind == "marker" and first.marker_id != second.marker_id
