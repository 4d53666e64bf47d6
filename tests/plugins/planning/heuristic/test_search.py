"""Looking for an unseen object inside closed containers (and closing them again)."""

from __future__ import annotations

from step_framework.types import Subgoal, ends_subgoal
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams
from step_plugins.sapien_env.vocabulary import VOCABULARY


def test_an_unseen_object_is_looked_for_inside_a_closed_container(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=0, search_after_explores=1), VOCABULARY)
    points = markers((0.5, 0.5))
    subgoal = Subgoal("navigate", "Apple")
    explore = planner.decide(make_input(points, None, subgoal)).decision
    assert explore.kind == "marker"  # explores first
    cabinet = make_input(points, None, subgoal)
    cabinet.subgoals = (subgoal, Subgoal("pickup", "Apple"))  # it has to be picked up: worth opening things
    cabinet.segmentation.categories = ("Floor", "Wall", "Fridge", "Apple", "Cabinet")
    cabinet.segmentation.class_ids[40:80, 60:100] = 4
    cabinet.observation.depth[40:80, 60:100] = 1.0
    reply = planner.decide(cabinet)
    decision = reply.decision
    assert decision.kind == "interaction" and decision.action == "OpenObject" and decision.target == "Cabinet"
    assert not ends_subgoal(cabinet.subgoal, decision, True)
    assert "inside the Cabinet" in reply.reasoning
    # the Apple is not inside: it closes the cabinet again before searching on
    after = make_input(points, None, subgoal)
    after.subgoals = cabinet.subgoals
    after.segmentation.categories = cabinet.segmentation.categories
    after.segmentation.class_ids[40:80, 60:100] = 4
    after.observation.depth[40:80, 60:100] = 1.0
    after.history = [decision]
    replies = []
    for _ in range(4):
        next_reply = planner.decide(after)
        replies.append(next_reply)
        after.history.append(next_reply.decision)
        if next_reply.decision.kind != "base_action":
            break
    looks = [r.decision.describe() for r in replies if r.decision.kind == "base_action"]
    assert looks and looks[0] == "LookDown" and "look into the Cabinet" in replies[0].reasoning
    close = after.history[-1]
    assert close.kind == "interaction" and close.action == "CloseObject" and close.target == "Cabinet"
