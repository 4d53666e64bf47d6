"""The expert through the core episode loop: every task type solved; SR, GC, PLW and SPL."""

from __future__ import annotations

import pytest

from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.metrics import summarize
from step_framework.plugins import load_plugins
from step_framework.recipe import Recipe
from step_framework.run_info import RunInfo
from step_framework.stages import StageBase
from step_framework.types import Decision, PlannerReply
from step_plugins.sapien_env.expert_planner import ExpertPlanner


@pytest.fixture(scope="module")
def hook():
    return load_plugins().hook


def _run(env, planner, episodes, hook, tmp_path):
    recipe = Recipe.model_validate({"name": "t", "environment": {"type": "sapien"}, "planner": {"type": "expert"}})
    runner = EpisodeRunner(Stages(environment=env, planner=planner), hook, RunInfo(recipe, tmp_path), Limits())
    return [runner.run_episode(e) for e in episodes]


def test_expert_solves_every_task_type_of_valid_unseen(env, episodes, hook, tmp_path):
    results = _run(env, ExpertPlanner(env), episodes, hook, tmp_path)
    for episode, result in zip(episodes, results):
        assert result.error is None, result.error
        assert result.success, (episode.episode_id, episode.task_type, result.stop_reason)
        assert result.steps == episode.expert_length
        assert result.failed_actions == 0
    metrics = summarize(results)
    assert metrics["sr"] == 1.0 and metrics["gc"] == 1.0
    assert metrics["plw_sr"] == 1.0 and metrics["plw_gc"] == 1.0
    nav = [r for r in results if r.task_type == "objectnav"]
    assert nav and all(r.shortest_path_m is not None and r.path_length_m >= r.shortest_path_m for r in nav)
    # ℓ is a lower bound (the region within 1 m, visibility not required), so the expert's SPL
    # is below 1 where the nearest such point cannot see the target (e.g. behind a wall)
    assert 0.0 < metrics["spl"] <= 1.0 and metrics["spl"] == summarize(nav)["spl"]


class Detour(StageBase):
    """Two useless turns, then the expert: path-length weighting must charge them."""

    def __init__(self, env):
        self.expert = ExpertPlanner(env)
        self.turns = 0

    def reset(self, episode):
        self.turns = 0

    def decide(self, planner_input):
        if self.turns < 2:
            self.turns += 1
            return PlannerReply(Decision(kind="base_action", action="RotateLeft" if self.turns == 1 else "RotateRight"))
        return self.expert.decide(planner_input)


def test_path_length_weighting_charges_extra_steps(env, episodes, hook, tmp_path):
    picked = [e for e in episodes if e.task_type != "objectnav"][:2]
    results = _run(env, Detour(env), picked, hook, tmp_path)
    assert all(r.success and r.steps == r.expert_length + 2 for r in results)
    expected = sum(r.expert_length * r.expert_length / (r.expert_length + 2) for r in results) / sum(
        r.expert_length for r in results)
    assert summarize(results)["plw_sr"] == pytest.approx(expected)


def test_expert_takes_over_an_episode_another_policy_started(env, episodes):
    episode = next(e for e in episodes if e.task_type.startswith("pick_") and e.expert_length > 20)
    env.reset(episode)
    recorded = []
    while (action := env.expert_next_action()) is not None:
        env.step(action)
        recorded.append(action)
    env.reset(episode)  # another policy plays the first 60 %, then the expert takes over
    cut = int(len(recorded) * 0.6)
    for action in recorded[:cut]:
        assert env.step(action).last_action_success
    env._expert = None
    steps = cut
    while (action := env.expert_next_action()) is not None:
        assert env.step(action).last_action_success
        steps += 1
    assert env.goal_status(stopped=True).success and steps == episode.expert_length


def test_stored_expert_actions_replay_to_success(env, episodes):
    episode = episodes[3]
    steps = list(env.replay_expert(episode))
    assert len(steps) == episode.expert_length
    assert all(obs.last_action_success for _, obs in steps)
    poses = [a["pose"] for a in episode.info["expert_actions"]]
    assert [(o.pose.x, o.pose.y, o.pose.heading_deg, o.camera_pitch_deg) for _, o in steps] == [tuple(p) for p in poses]
    assert env.goal_status(stopped=True).success


class StopAtOnce(StageBase):
    """Declares victory before acting: it must score nothing."""

    def decide(self, planner_input):
        return PlannerReply(Decision(kind="stop"))


def test_no_episode_is_won_or_partly_won_before_acting(env, episodes, hook, tmp_path):
    results = _run(env, StopAtOnce(), episodes, hook, tmp_path)
    assert [(r.episode_id, r.conditions_met) for r in results if r.conditions_met] == []
