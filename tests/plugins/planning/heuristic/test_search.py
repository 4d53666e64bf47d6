"""Looking for an unseen object inside closed containers (and closing them again)."""

from __future__ import annotations

from step_framework.types import Subgoal
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams


def test_an_unseen_object_is_looked_for_inside_a_closed_container(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=0, search_after_explores=1))
    points = markers((0.5, 0.5))
    subgoal = Subgoal("navigate", "Apple")
    explore = planner.decide(make_input(points, None, subgoal))
    assert explore.kind == "marker"  # explores first
    cabinet = make_input(points, None, subgoal)
    cabinet.subgoals = (subgoal, Subgoal("pickup", "Apple"))  # it has to be picked up: worth opening things
    cabinet.segmentation.categories = ("Floor", "Wall", "Fridge", "Apple", "Cabinet")
    cabinet.segmentation.class_ids[40:80, 60:100] = 4
    cabinet.observation.depth[40:80, 60:100] = 1.0
    decision = planner.decide(cabinet)
    assert decision.kind == "interaction" and decision.action == "OpenObject" and decision.target == "Cabinet"
    assert not decision.completes_subgoal
    assert "inside the Cabinet" in decision.reasoning
    # the Apple is not inside: it closes the cabinet again before searching on
    after = make_input(points, None, subgoal)
    after.subgoals = cabinet.subgoals
    after.segmentation.categories = cabinet.segmentation.categories
    after.segmentation.class_ids[40:80, 60:100] = 4
    after.observation.depth[40:80, 60:100] = 1.0
    after.history = [decision]
    looks = []
    for _ in range(4):
        next_decision = planner.decide(after)
        after.history.append(next_decision)
        if next_decision.kind != "base_action":
            break
        looks.append(next_decision.describe())
    assert looks and looks[0] == "LookDown" and "look into the Cabinet" in after.history[1].reasoning
    close = after.history[-1]
    assert close.kind == "interaction" and close.action == "CloseObject" and close.target == "Cabinet"
