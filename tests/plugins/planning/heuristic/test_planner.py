"""The planner as a stage: whole episodes in the analytic kitchen, dispatch, memory, build."""

from __future__ import annotations

import pydantic
import pytest

from step_framework.errors import UserError
from step_framework.loop import EpisodeRunner, Limits
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, Subgoal, ends_subgoal
from step_plugins.planning.heuristic import HeuristicPlanner, build, target_of
from step_plugins.planning.heuristic.memory import EpisodeMemory, SubgoalMemory
from step_plugins.planning.params import HeuristicParams
from step_plugins.sapien_env.vocabulary import VOCABULARY


def test_objectnav_finds_the_fridge_and_stops_near_it(kitchen_world, kitchen_stages, recording_hook):
    episode = EpisodeSpec("nav", "objectnav", "Find the fridge.", subgoals=(Subgoal("navigate", "Fridge"),))
    runner = EpisodeRunner(kitchen_stages(kitchen_world), recording_hook, None, Limits(max_steps=200))
    result = runner.run_episode(episode)
    assert result.error is None, result.error
    assert result.success and result.stop_reason == "stop"
    assert result.planner_calls * 4 <= result.steps + 4  # point-level: several actions per call
    final_input, final = recording_hook.replies[-1]
    assert final.decision.kind == "stop" and "Fridge is in view" in final.reasoning


def test_pickup_the_apple_on_the_table_from_the_rules_decomposer(kitchen_world, run_kitchen):
    episode = EpisodeSpec("pick", "pickup", "Pick up the apple.", subgoals=(Subgoal("navigate", "Apple"),
                                                                          Subgoal("pickup", "Apple")))
    result = run_kitchen(kitchen_world, episode, decomposer="rules")
    assert result.error is None, result.error
    assert kitchen_world.held == "Apple" and result.success
    assert result.stop_reason == "subgoals_done"


def test_put_without_the_object_in_hand_picks_it_up_first(make_input):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    inp = make_input({}, "Apple", Subgoal("put", "Apple", "Fridge"), depth_m=1.0, held=None)
    reply = planner.decide(inp)
    decision = reply.decision
    assert decision.kind == "interaction" and decision.action == "PickupObject" and decision.target == "Apple"
    assert not ends_subgoal(inp.subgoal, decision, True)  # the put is still to do
    assert "not holding the Apple" in reply.reasoning


def test_navigate_is_done_when_the_target_is_close_and_visible(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    decision = planner.decide(make_input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=0.9)).decision
    assert decision.kind == "stop"
    far = planner.decide(make_input(markers((0.75, 0.0)), "Fridge", Subgoal("navigate", "Fridge"), depth_m=1.6))
    assert far.decision.kind == "marker"


@pytest.mark.parametrize("bad", [{"reach_m": 2.0}, {"min_target_pixels": 0}, {"nope": 1}])
def test_params_are_validated(bad):
    with pytest.raises(pydantic.ValidationError):
        HeuristicParams(**bad)


def test_a_new_subgoal_gets_a_new_subgoal_memory_and_keeps_the_episode_memory(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=1), VOCABULARY)
    first = make_input(markers((0.5, 0.0)), None, Subgoal("navigate", "Apple"))
    planner.decide(first)  # the scan turn
    planner.decide(first)  # an exploration marker
    episode, subgoal = planner.episode, planner.subgoal
    assert subgoal.decisions == 2 and subgoal.explores == 1 and episode.scans == 1 and episode.walked
    second = make_input(markers((0.5, 0.0)), None, Subgoal("navigate", "Fridge"))
    second.subgoal_index = 1
    planner.decide(second)
    assert planner.episode is episode and planner.subgoal is not subgoal
    assert planner.subgoal.key == (1, Subgoal("navigate", "Fridge")) and planner.subgoal.decisions == 1
    planner.decide(second)
    assert planner.subgoal.decisions == 2  # the same subgoal keeps its memory


def test_reset_forgets_the_episode():
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    planner.episode.scans, planner.subgoal.failures = 3, 2
    planner.reset(EpisodeSpec("x", "t", ""))
    assert planner.episode == EpisodeMemory() and planner.subgoal == SubgoalMemory()


def test_without_a_subgoal_it_explores_briefly_then_stops(make_input, markers):
    planner = HeuristicPlanner(HeuristicParams(max_scan_rotations=0, max_decisions_without_subgoal=2), VOCABULARY)
    inp = make_input(markers((0.5, 0.0)), None, None)
    kinds = [planner.decide(inp).decision.kind for _ in range(3)]
    assert kinds == ["marker", "marker", "stop"]


def test_build_gives_the_planner_the_environments_vocabulary(kitchen_world):
    planner = build(HeuristicParams(), BuildContext(seed=0, stages={"environment": kitchen_world}))
    assert planner.vocabulary is kitchen_world.vocabulary()


def test_build_without_an_environment_is_a_user_error():
    with pytest.raises(UserError, match="vocabulary"):
        build(HeuristicParams(), BuildContext(seed=0))


def test_the_reply_carries_the_reasoning_and_its_cost(make_input):
    reply = HeuristicPlanner(HeuristicParams(), VOCABULARY).decide(
        make_input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=0.9))
    assert reply.raw_text == f"Reasoning: {reply.reasoning}\nDecision: {reply.decision.describe()}"
    assert not reply.parse_failed and reply.tokens_in == reply.tokens_out == 0
    assert reply.latency_ms is not None and reply.latency_ms >= 0


def test_the_target_of_a_put_is_its_receptacle():
    assert target_of(Subgoal("put", "Apple", "Fridge")) == "Fridge"
    assert target_of(Subgoal("pickup", "Apple")) == "Apple"


@pytest.mark.parametrize("navigate", [True, False])
def test_navigate_off_keeps_every_decision_point_level(kitchen_world, kitchen_stages, recording_hook, navigate):
    """With ``navigate: false`` (the data engine's search teacher) the planner heads for places
    with markers and turns only; the same episode with it on walks to the fridge by category."""
    episode = EpisodeSpec("nav", "objectnav", "Find the fridge.", subgoals=(Subgoal("navigate", "Fridge"),))
    runner = EpisodeRunner(kitchen_stages(kitchen_world, navigate=navigate), recording_hook, None, Limits(max_steps=200))
    result = runner.run_episode(episode)
    assert result.error is None, result.error
    kinds = {reply.decision.kind for _, reply in recording_hook.replies}
    assert ("navigate" in kinds) == navigate
    assert result.success
