"""Acting on a target in reach."""

from __future__ import annotations

from step_framework.types import Subgoal
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams


def test_target_in_reach_gives_the_interaction_that_completes_the_subgoal(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams())
    decision = planner.decide(make_input(markers((0.5, 0.0)), "Apple", Subgoal("pickup", "Apple"), depth_m=0.9))
    assert decision.kind == "interaction" and decision.action == "PickupObject"
    assert decision.target == "Apple" and decision.completes_subgoal
    put = planner.decide(make_input({}, "Fridge", Subgoal("put", "Apple", "Fridge"), depth_m=1.0, held="Apple"))
    assert put.kind == "interaction" and put.action == "PutObject" and put.target == "Fridge"
    assert put.completes_subgoal


def test_a_closed_receptacle_is_opened_before_putting(make_input):
    planner = HeuristicPlanner(HeuristicParams())
    subgoal = Subgoal("put", "Apple", "Fridge")
    put = planner.decide(make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple"))
    retry = make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple")
    retry.history, retry.feedback = [put], "the Fridge is closed"
    decision = planner.decide(retry)
    assert decision.kind == "interaction" and decision.action == "OpenObject" and decision.target == "Fridge"
    assert not decision.completes_subgoal and "closed; I open it first" in decision.reasoning
    assert planner.subgoal.failures == 1


def test_an_effect_that_already_holds_completes_the_subgoal(make_input):
    planner = HeuristicPlanner(HeuristicParams())
    subgoal = Subgoal("open", "Fridge")
    first = planner.decide(make_input({}, "Fridge", subgoal, depth_m=1.0))
    assert first.action == "OpenObject" and first.completes_subgoal
    again = make_input({}, "Fridge", subgoal, depth_m=1.0)
    again.history, again.feedback = [first], "the Fridge is already open"
    decision = planner.decide(again)
    assert decision.kind == "stop" and "already is as the subgoal wants" in decision.reasoning
