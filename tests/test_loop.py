"""The episode loop's contract with planners: subgoals, limits, navigation without a local planner."""

from __future__ import annotations

import time
from pathlib import Path

from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.metrics import summarize
from step_framework.plugins import load_plugins
from step_framework.recipe import Recipe
from step_framework.run_info import RunInfo
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Decision, EpisodeSpec, FailureCode, PlannerReply, Subgoal

TOY = str(Path(__file__).parent / "toy" / "toy_plugin.py")


class Scripted(StageBase):
    """Plays back a list of decisions, then stops."""

    def __init__(self, decisions):
        self.decisions = list(decisions)
        self.seen = []
        self.failures = []

    def decide(self, planner_input):
        self.seen.append((planner_input.subgoal_index, planner_input.feedback))
        self.failures.append(planner_input.failure)
        return PlannerReply(self.decisions.pop(0) if self.decisions else Decision(kind="stop"))


class TwoSubgoals(StageBase):
    def decompose(self, episode: EpisodeSpec):
        return [Subgoal("navigate", "Goal"), Subgoal("navigate", "Goal")]


def _runner(planner, tmp_path, limits=Limits(), decomposer=None, wrap_environment=lambda env: env):
    plugins = load_plugins([TOY], autoload=False)
    env_spec = plugins.stages.get("environment", "toy_grid")
    env = wrap_environment(env_spec.build(env_spec.params(), BuildContext(seed=0)))
    recipe = Recipe.model_validate({"name": "t", "environment": {"type": "toy_grid"}, "planner": {"type": "x"}})
    stages = Stages(environment=env, planner=planner, task_decomposer=decomposer)
    return EpisodeRunner(stages, plugins.hook, RunInfo(recipe, tmp_path), limits), env.episodes()[0]


def test_stop_advances_subgoals_and_the_last_stop_ends(tmp_path):
    planner = Scripted([Decision(kind="base_action", action="RotateLeft"), Decision(kind="stop"),
                        Decision(kind="base_action", action="RotateLeft")])
    runner, episode = _runner(planner, tmp_path, decomposer=TwoSubgoals())
    result = runner.run_episode(episode)
    assert result.stop_reason == "stop" and result.steps == 2
    assert [index for index, _ in planner.seen] == [0, 0, 1, 1]


def test_goal_status_is_told_whether_the_planner_stopped(tmp_path):
    """``stopped`` is True only when the planner's stop ended the episode, not on a limit."""
    cases = [([Decision(kind="base_action", action="RotateLeft")], Limits(), "stop", True),
             ([Decision(kind="base_action", action="RotateLeft")] * 9, Limits(max_steps=3), "max_steps", False),
             ([Decision(kind="base_action", action="LookUp")] * 9, Limits(max_failed_actions=2),
              "max_failed_actions", False)]
    for decisions, limits, reason, stopped in cases:
        runner, episode = _runner(Scripted(decisions), tmp_path, limits=limits)
        env, told = runner.stages.environment, []
        status = env.goal_status
        env.goal_status = lambda stopped, status=status, told=told: told.append(stopped) or status(stopped)
        assert runner.run_episode(episode).stop_reason == reason
        assert told == [stopped], reason


def test_failed_actions_end_the_episode_and_feed_back(tmp_path):
    planner = Scripted([Decision(kind="base_action", action="LookUp")] * 20)
    runner, episode = _runner(planner, tmp_path, limits=Limits(max_failed_actions=3))
    result = runner.run_episode(episode)
    assert result.stop_reason == "max_failed_actions" and result.failed_actions == 3
    assert "not supported" in planner.seen[1][1]


def test_max_steps(tmp_path):
    planner = Scripted([Decision(kind="base_action", action="RotateLeft")] * 50)
    runner, episode = _runner(planner, tmp_path, limits=Limits(max_steps=7))
    result = runner.run_episode(episode)
    assert result.stop_reason == "max_steps" and result.steps == 7


def test_navigation_without_a_local_planner_is_an_episode_error(tmp_path):
    runner, episode = _runner(Scripted([Decision(kind="navigate", target="Goal")]), tmp_path)
    result = runner.run_episode(episode)
    assert result.stop_reason == "error" and "no local_planner" in result.error


def test_a_marker_not_on_the_view_is_reported_back(tmp_path):
    planner = Scripted([Decision(kind="marker", marker_id=4)])
    runner, episode = _runner(planner, tmp_path)
    runner.run_episode(episode)
    assert planner.seen[1][1] == "marker 4 is not on the current view"


class TwoPickups(StageBase):
    def decompose(self, episode: EpisodeSpec):
        return [Subgoal("pickup", "Goal"), Subgoal("pickup", "Goal")]


def test_a_failed_interaction_of_the_subgoal_does_not_end_it_and_its_code_is_fed_back(tmp_path):
    planner = Scripted([Decision(kind="interaction", action="PickupObject", target="Goal")])
    runner, episode = _runner(planner, tmp_path, decomposer=TwoPickups())
    runner.run_episode(episode)
    assert planner.seen[1][0] == 0  # the grid world cannot pick anything up: still subgoal 0
    assert planner.failures[:2] == [None, FailureCode.UNKNOWN_ACTION]


class Spinner(StageBase):
    """A local planner that never arrives."""

    def plan(self, semantic_map, goal, observation):
        from step_framework.types import LocalPlan

        return LocalPlan(status="move", action="RotateLeft")


class FakeMapper(StageBase):
    def update(self, observation, segmentation):
        from step_framework.types import SemanticMap

        import numpy as np

        return SemanticMap(np.zeros((2, 4, 4), np.uint8), (), 0.25, (0.0, 0.0), observation.pose)


def test_running_out_of_local_steps_is_a_failure_fed_back(tmp_path):
    planner = Scripted([Decision(kind="navigate", target="Goal")])
    runner, episode = _runner(planner, tmp_path, limits=Limits(max_local_steps=5), decomposer=TwoSubgoals())
    runner.stages.local_planner = Spinner()
    runner.stages.mapper = FakeMapper()
    result = runner.run_episode(episode)
    assert planner.seen[1] == (0, "goal not reached after 5 moves")  # not advanced to subgoal 1
    assert planner.failures[1] is FailureCode.NOT_REACHED
    assert result.steps == 5


def test_planner_latency_is_measured_when_the_planner_does_not_report_it(tmp_path):
    planner = Scripted([Decision(kind="base_action", action="RotateLeft")])
    runner, episode = _runner(planner, tmp_path)
    result = runner.run_episode(episode)
    assert result.planner_calls == 2 and result.planner_latency_ms > 0


def test_an_observer_error_at_episode_end_is_recorded_in_the_result(tmp_path):
    class Broken:
        @staticmethod
        def step_episode_end(run, episode, result):
            raise ValueError("recorder disk full")

    runner, episode = _runner(Scripted([]), tmp_path)
    runner.hook = type("Hook", (), {"step_episode_start": lambda **k: None, "step_after_decision": lambda **k: None,
                                    "step_after_action": lambda **k: None, "step_episode_end": Broken.step_episode_end})
    result = runner.run_episode(episode)
    assert "recorder disk full" in result.error and result.success is False


def test_failure_codes_and_the_subgoal_reached_are_counted_in_extra(tmp_path):
    """``extra["failures"]`` counts each code seen; ``subgoal_index``/``subgoals`` say how far it got."""
    planner = Scripted([Decision(kind="marker", marker_id=4), Decision(kind="base_action", action="LookUp"),
                        Decision(kind="base_action", action="LookUp"), Decision(kind="stop")]
                       + [Decision(kind="base_action", action="RotateLeft")] * 9)
    runner, episode = _runner(planner, tmp_path, limits=Limits(max_steps=4), decomposer=TwoSubgoals())
    result = runner.run_episode(episode)
    assert result.extra["failures"] == {"marker_not_in_view": 1, planner.failures[2].value: 2}
    assert result.stop_reason in ("max_steps", "max_decisions")
    assert (result.extra["subgoal_index"], result.extra["subgoals"]) == (1, 2)


def test_a_run_without_failures_records_an_empty_count(tmp_path):
    runner, episode = _runner(Scripted([Decision(kind="stop")]), tmp_path)
    result = runner.run_episode(episode)
    assert result.extra == {"failures": {}, "subgoal_index": 0, "subgoals": 0, "trajectory": result.extra["trajectory"]}


def test_the_local_planner_s_failures_are_counted(tmp_path):
    planner = Scripted([Decision(kind="navigate", target="Goal")])
    runner, episode = _runner(planner, tmp_path, limits=Limits(max_local_steps=3))
    runner.stages.local_planner = Spinner()
    runner.stages.mapper = FakeMapper()
    assert runner.run_episode(episode).extra["failures"] == {"not_reached": 1}


class _Slow:
    """Delegates to a stage, sleeping ``delay_s`` in each call of ``method``."""

    def __init__(self, stage, method, delay_s):
        self._stage, self._method, self._delay_s = stage, method, delay_s

    def __getattr__(self, name):
        attribute = getattr(self._stage, name)
        if name not in self._method:
            return attribute

        def slowed(*args, **kwargs):
            time.sleep(self._delay_s)
            return attribute(*args, **kwargs)

        return slowed


def test_the_environment_s_own_time_is_measured_apart_from_the_stages(tmp_path):
    planner = _Slow(Scripted([Decision(kind="base_action", action="RotateLeft")] * 3), ("decide",), 0.03)
    runner, episode = _runner(planner, tmp_path, wrap_environment=lambda env: _Slow(env, ("reset", "step"), 0.02))
    result = runner.run_episode(episode)
    assert result.steps == 3 and result.planner_calls == 4
    assert 4 * 0.02 <= result.environment_s < 4 * 0.02 + 0.03  # reset and 3 steps, no planner call
    assert result.duration_s >= result.environment_s + 4 * 0.03
    metrics = summarize([result, result])
    assert metrics["environment_s"] == round(2 * result.environment_s, 3)
    assert metrics["duration_s"] == round(2 * result.duration_s, 3)
