"""Getting to a target that is in view but out of reach, with markers and without."""

from __future__ import annotations

from step_framework.types import FailureCode, Subgoal
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams
from step_plugins.sapien_env.vocabulary import VOCABULARY


def test_visible_far_target_picks_the_marker_nearest_to_it(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    points = markers((1.0, 1.0), (2.25, 0.0), (1.0, -1.0))
    reply = planner.decide(make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0))
    assert reply.decision.kind == "marker" and reply.decision.marker_id == 2
    assert "Fridge" in reply.reasoning and "Marker 2" in reply.reasoning
    assert reply.raw_text.endswith("Decision: marker 2")


def test_a_marker_reported_unreachable_is_not_chosen_again(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    points = markers((1.0, 1.0), (2.25, 0.0), (1.0, -1.0))
    first = planner.decide(make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)).decision
    assert first.kind == "marker" and first.marker_id == 2
    again = make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    again.history, again.failure = [first], FailureCode.UNREACHABLE
    again.feedback = "no path to point (2.25, 0.00): it is walled off on the current map"
    second = planner.decide(again)
    assert not (second.decision.kind == "marker" and second.decision.marker_id == 2)
    assert "walled off" in second.reasoning


def test_a_marker_that_went_fine_may_be_chosen_again(make_input, markers):
    """The counterpart of the test above: without a failure code the same marker still wins."""
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    points = markers((1.0, 1.0), (2.25, 0.0), (1.0, -1.0))
    first = planner.decide(make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)).decision
    again = make_input(points, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    again.history = [first]
    second = planner.decide(again).decision
    assert second.kind == "marker" and second.marker_id == 2


def test_without_markers_it_turns_towards_a_visible_target_and_steps_ahead(make_input):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    inp = make_input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    inp.prompted_view = None  # rgb-only: no markers drawn
    decision = planner.decide(inp).decision
    assert decision.kind == "base_action" and decision.action == "MoveAhead"
