"""A runner's observer is told what the life-cycle hooks are told, at the same moments."""

from __future__ import annotations

import json
from pathlib import Path

from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.observer import EpisodeObserver
from step_framework.plugins import load_plugins
from step_framework.recipe import Recipe
from step_framework.run_info import RunInfo
from step_framework.stages import BuildContext

TOY = Path(__file__).parent / "toy"


class Recording(EpisodeObserver):
    """Keeps each call in the shape the test observer plugin logs its hooks."""

    def __init__(self) -> None:
        self.events: list[dict] = []

    def episode_start(self, episode, observation):
        self.events.append({"event": "episode_start", "episode": episode.episode_id, "step": observation.step})

    def after_decision(self, episode, planner_input, reply):
        self.events.append({"event": "after_decision", "episode": episode.episode_id,
                            "decision": reply.decision.describe(), "step": planner_input.step})

    def after_action(self, episode, action, observation):
        self.events.append({"event": "after_action", "episode": episode.episode_id, "action": action.name,
                            "ok": observation.last_action_success})


def _runner(tmp_path: Path, observer: EpisodeObserver, limits: Limits = Limits()):
    plugins = load_plugins([str(TOY / "toy_plugin.py"), str(TOY / "observer_plugin.py")], autoload=False)
    built = []
    for kind, name in (("environment", "toy_grid"), ("planner", "toy_greedy")):
        spec = plugins.stages.get(kind, name)
        built.append(spec.build(spec.params(), BuildContext(seed=0)))
    environment, planner = built
    recipe = Recipe.model_validate({"name": "t", "environment": {"type": "toy_grid"}, "planner": {"type": "toy_greedy"}})
    runner = EpisodeRunner(Stages(environment=environment, planner=planner), plugins.hook, RunInfo(recipe, tmp_path),
                           limits, observer)
    return runner, environment.episodes()


def test_the_observer_sees_what_the_hooks_see_in_the_same_order(tmp_path, monkeypatch):
    log = tmp_path / "hooks.jsonl"
    monkeypatch.setenv("STEP_TEST_OBSERVER_LOG", str(log))
    observer = Recording()
    runner, episodes = _runner(tmp_path, observer)
    results = [runner.run_episode(episode) for episode in episodes[:2]]
    hooked = [json.loads(line) for line in log.read_text().splitlines()]
    hooked = [{k: v for k, v in e.items() if k != "pid"} for e in hooked if e["event"] != "episode_end"]
    assert observer.events == hooked
    decisions = [e for e in observer.events if e["event"] == "after_decision"]
    actions = [e for e in observer.events if e["event"] == "after_action"]
    assert len(decisions) == sum(r.planner_calls for r in results) and decisions[-1]["decision"] == "stop"
    assert len(actions) == sum(r.steps for r in results) > 0


def test_an_observer_that_raises_ends_its_episode_as_an_error(tmp_path):
    class Broken(EpisodeObserver):
        def after_action(self, episode, action, observation):
            raise RuntimeError("the observer's own bug")

    runner, episodes = _runner(tmp_path, Broken())
    result = runner.run_episode(episodes[0])
    assert result.stop_reason == "error" and result.steps == 1
    assert "the observer's own bug" in result.error and result.success is False
