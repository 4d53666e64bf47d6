"""Getting to a target that is in view but out of reach, with markers and without."""

from __future__ import annotations

from step_framework.types import Subgoal
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams


def test_visible_far_target_picks_the_marker_nearest_to_it(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams())
    points = markers((1.0, 1.0), (2.25, 0.0), (1.0, -1.0))
    decision = planner.decide(make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0))
    assert decision.kind == "marker" and decision.marker_id == 2
    assert "Fridge" in decision.reasoning and "Marker 2" in decision.reasoning
    assert decision.raw_text.endswith("Decision: marker 2")


def test_a_marker_reported_unreachable_is_not_chosen_again(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams())
    points = markers((1.0, 1.0), (2.25, 0.0), (1.0, -1.0))
    first = planner.decide(make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0))
    assert first.kind == "marker" and first.marker_id == 2
    again = make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    again.history, again.feedback = [first], "no path to point (2.25, 0.00): it is walled off on the current map"
    second = planner.decide(again)
    assert not (second.kind == "marker" and second.marker_id == 2)
    assert "walled off" in second.reasoning


def test_without_markers_it_turns_towards_a_visible_target_and_steps_ahead(make_input):
    planner = HeuristicPlanner(HeuristicParams())
    inp = make_input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    inp.prompted_view = None  # rgb-only: no markers drawn
    decision = planner.decide(inp)
    assert decision.kind == "base_action" and decision.action == "MoveAhead"
