"""ObjectNav's evaluation: success needs the planner's stop; SPL's shortest path bounds every success;
each result names its target's room, and step-report breaks SR down by it (Tab. 5)."""

from __future__ import annotations

import pytest
import yaml

from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.metrics import summarize
from step_framework.plugins import load_plugins
from step_framework.recipe import Recipe
from step_framework.report import group_runs, load_runs, tab5
from step_framework.report.tables import ROOM_ORDER
from step_framework.run_info import RunInfo
from step_framework.runner import run_file
from step_framework.stages import StageBase
from step_framework.types import Decision, PlannerReply
from step_plugins.sapien_env import layout
from step_plugins.sapien_env.environment import SapienEnvironment
from step_plugins.sapien_env.expert_planner import ExpertPlanner
from step_plugins.sapien_env.params import SapienEnvParams


@pytest.fixture(scope="module")
def hook():
    return load_plugins().hook


@pytest.fixture(scope="module")
def nav_env():
    environment = SapienEnvironment(SapienEnvParams(split="custom", episodes=4, seed_start=300,
                                                    task_types=("objectnav",), episodes_dir=None))
    yield environment
    environment.close()


@pytest.fixture(scope="module")
def nav_episodes(nav_env):
    episodes = nav_env.episodes()
    assert len(episodes) >= 3 and all(e.task_type == "objectnav" for e in episodes)
    return episodes


def _run(env, planner, episodes, hook, tmp_path, limits=Limits()):
    recipe = Recipe.model_validate({"name": "t", "environment": {"type": "sapien"}, "planner": {"type": "expert"}})
    runner = EpisodeRunner(Stages(environment=env, planner=planner), hook, RunInfo(recipe, tmp_path), limits)
    return [runner.run_episode(e) for e in episodes]


class NeverStops(StageBase):
    """The expert's walk without its stop: when the expert is done it turns left and right forever."""

    def __init__(self, env):
        self.expert = ExpertPlanner(env)
        self.turns = 0

    def reset(self, episode):
        self.turns = 0

    def decide(self, planner_input):
        reply = self.expert.decide(planner_input)
        if reply.decision.kind != "stop":
            return reply
        self.turns += 1
        return PlannerReply(Decision(kind="base_action", action="RotateLeft" if self.turns % 2 else "RotateRight"))


class Wander(StageBase):
    """A few moves of its own (a detour), then the expert takes over from wherever it stands."""

    def __init__(self, env, moves):
        self.expert = ExpertPlanner(env)
        self.moves = moves
        self.done = 0

    def reset(self, episode):
        self.done = 0
        self.expert.environment._expert = None

    def decide(self, planner_input):
        if self.done < len(self.moves):
            self.done += 1
            return PlannerReply(Decision(kind="base_action", action=self.moves[self.done - 1]))
        return self.expert.decide(planner_input)


def test_the_expert_stops_right_and_scores(nav_env, nav_episodes, hook, tmp_path):
    results = _run(nav_env, ExpertPlanner(nav_env), nav_episodes, hook, tmp_path)
    assert all(r.success and r.stop_reason == "stop" and r.conditions_met == 1 for r in results), results


def test_a_planner_that_never_stops_scores_nothing_next_to_the_target(nav_env, nav_episodes, hook, tmp_path):
    for episode in nav_episodes:
        limits = Limits(max_steps=episode.expert_length + 10)  # an even number of turns after the walk
        (result,) = _run(nav_env, NeverStops(nav_env), [episode], hook, tmp_path, limits)
        assert result.stop_reason == "max_steps"
        assert not result.success and result.conditions_met == 0
        assert nav_env.goal_status(stopped=True).success  # it stands where a stop would have won
    assert summarize([result])["sr"] == 0.0 and summarize([result])["spl"] == 0.0


def test_no_successful_path_is_shorter_than_the_shortest_path(nav_env, nav_episodes, hook, tmp_path):
    planners = [ExpertPlanner(nav_env), Wander(nav_env, ["RotateLeft", "MoveAhead", "MoveAhead"]),
                Wander(nav_env, ["RotateRight", "MoveAhead", "RotateRight", "MoveAhead"]),
                Wander(nav_env, ["MoveAhead"] * 3)]
    results = []
    for planner in planners:
        results += _run(nav_env, planner, nav_episodes, hook, tmp_path)
    won = [r for r in results if r.success]
    assert len(won) >= len(nav_episodes) * 2
    for r in won:
        assert r.shortest_path_m is not None and r.path_length_m >= r.shortest_path_m - 1e-9, r
    spl = summarize(results)["spl"]
    assert spl is not None and 0.0 < spl <= 1.0


def test_spl_is_reported_for_objectnav_only(env, episodes):
    assert {e.task_type for e in episodes if e.shortest_path_m is not None} == {"objectnav"}


def test_each_result_names_its_targets_room(nav_env, nav_episodes, hook, tmp_path, env, episodes):
    results = _run(nav_env, ExpertPlanner(nav_env), nav_episodes, hook, tmp_path)
    for episode, result in zip(nav_episodes, results):
        info = episode.info
        scene = layout.generate(info["layout_seed"], info["n_rooms"], info["object_seed"])  # rebuilt apart
        target = scene.instances[info["task"]["subgoal_ids"][0]]
        assert target.category == info["task"]["slots"]["obj"]
        assert result.extra["target_room"] == scene.rooms[target.room].kind
    assert {r.extra["target_room"] for r in results} <= set(ROOM_ORDER)  # the names step-report orders
    env.reset(next(e for e in episodes if e.task_type != "objectnav"))
    assert env.goal_status(stopped=True).extra == {}  # ALFRED types have no target room


def test_step_report_breaks_a_real_runs_objectnav_sr_down_by_room(tmp_path):
    recipe = {"name": "nav", "environment": {"type": "sapien", "params": {
        "split": "custom", "episodes": 2, "seed_start": 300, "task_types": ["objectnav"], "episodes_dir": None}},
        "planner": {"type": "expert"}, "run": {"out_dir": str(tmp_path / "nav")}}
    path = tmp_path / "nav.yaml"
    path.write_text(yaml.safe_dump(recipe))
    outcome = run_file(path, show_progress=False)
    table = tab5(group_runs(load_runs([outcome.run_dir])))
    row = dict(zip(table.csv_columns, table.csv_rows[0]))
    rooms = [c[:-2] for c in table.csv_columns if c.endswith("_n") and c != "all_n"]
    assert rooms and "unknown" not in rooms and set(rooms) <= set(ROOM_ORDER)
    assert sum(row[f"{room}_n"] for room in rooms) == row["all_n"] == 2 and row["all_sr"] == 1.0
