"""Acting on a target in reach."""

from __future__ import annotations

from step_framework.types import FailureCode, Subgoal, ends_subgoal
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams
from step_plugins.sapien_env.vocabulary import VOCABULARY


def test_target_in_reach_gives_the_interaction_that_completes_the_subgoal(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    inp = make_input(markers((0.5, 0.0)), "Apple", Subgoal("pickup", "Apple"), depth_m=0.9)
    decision = planner.decide(inp).decision
    assert decision.kind == "interaction" and decision.action == "PickupObject"
    assert decision.target == "Apple" and ends_subgoal(inp.subgoal, decision, True)
    put_inp = make_input({}, "Fridge", Subgoal("put", "Apple", "Fridge"), depth_m=1.0, held="Apple")
    put = planner.decide(put_inp).decision
    assert put.kind == "interaction" and put.action == "PutObject" and put.target == "Fridge"
    assert ends_subgoal(put_inp.subgoal, put, True)


def test_a_closed_receptacle_is_opened_before_putting(make_input):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    subgoal = Subgoal("put", "Apple", "Fridge")
    put = planner.decide(make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple")).decision
    retry = make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple")
    retry.history, retry.failure, retry.feedback = [put], FailureCode.CLOSED, "the Fridge is closed"
    reply = planner.decide(retry)
    decision = reply.decision
    assert decision.kind == "interaction" and decision.action == "OpenObject" and decision.target == "Fridge"
    assert not ends_subgoal(retry.subgoal, decision, True) and "closed; I open it first" in reply.reasoning
    assert planner.subgoal.failures == 1


def test_a_failure_other_than_closed_does_not_open_the_receptacle(make_input):
    """The counterpart of the test above: the failure code, not the put's failing, opens it."""
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    subgoal = Subgoal("put", "Apple", "Fridge")
    put = planner.decide(make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple")).decision
    retry = make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple")
    retry.history, retry.failure, retry.feedback = [put], FailureCode.OTHER, "the Fridge is closed"
    decision = planner.decide(retry).decision
    assert decision.kind == "interaction" and decision.action == "PutObject"
    assert planner.subgoal.failures == 1


def test_an_effect_that_already_holds_completes_the_subgoal(make_input):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    subgoal = Subgoal("open", "Fridge")
    first_inp = make_input({}, "Fridge", subgoal, depth_m=1.0)
    first = planner.decide(first_inp).decision
    assert first.action == "OpenObject" and ends_subgoal(first_inp.subgoal, first, True)
    again = make_input({}, "Fridge", subgoal, depth_m=1.0)
    again.history, again.failure, again.feedback = [first], FailureCode.ALREADY, "the Fridge is already open"
    reply = planner.decide(again)
    assert reply.decision.kind == "stop" and "already is as the subgoal wants" in reply.reasoning
