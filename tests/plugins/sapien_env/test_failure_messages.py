"""Failure messages are words for people: rewording every one leaves the default method's results alone."""

from __future__ import annotations

from pathlib import Path

from step_framework.loop import EpisodeRunner
from step_framework.run_info import RunInfo
from step_framework.runner import _episode_seed, _limits, build_stages, close_stages, prepare
from step_framework.seeding import seed_everything
from step_framework.types import WALL_CLOCK_FIELDS, FailureCode
from step_plugins.sapien_env import world

FULL = Path(__file__).parents[3] / "recipes" / "full.yaml"
#: valid_unseen episodes of the default method that have failed interactions (short ones).
EPISODES = ("valid_unseen-0001", "valid_unseen-0018", "valid_unseen-0019", "valid_unseen-0023")
TIMING = set(WALL_CLOCK_FIELDS)


def _run(tmp_path: Path) -> list[dict]:
    plugins, loaded = prepare(FULL)
    recipe = loaded.recipe
    stages = build_stages(recipe, plugins)
    try:
        runner = EpisodeRunner(stages, plugins.hook, RunInfo(recipe, tmp_path), _limits(recipe))
        chosen = [e for e in stages.environment.episodes() if e.episode_id in EPISODES]
        results = []
        for episode in chosen:
            seed_everything(_episode_seed(recipe, episode))
            results.append({k: v for k, v in runner.run_episode(episode).to_dict().items() if k not in TIMING})
        return results
    finally:
        close_stages(stages)


def test_every_message_has_a_code_and_fills_in():
    words = {"action": "PutObject", "name": "Mug", "held": "Apple", "state": "open", "distance": 2.0,
             "reach": 1.5, "lo": -30, "hi": 60}
    for key, (code, template) in world.MESSAGES.items():
        assert isinstance(code, FailureCode), key
        assert template.format(**words), key


def test_reworded_messages_change_no_result(tmp_path, monkeypatch):
    before = _run(tmp_path / "before")
    assert sum(r["failed_actions"] for r in before) >= 3  # the episodes do exercise failures
    reworded = {key: (code, f"[{key.upper()}] " + template[::-1].replace("{", "<").replace("}", ">"))
                for key, (code, template) in world.MESSAGES.items()}
    monkeypatch.setattr(world, "MESSAGES", reworded)
    assert world.fail("no_room", held="Apple", name="Mug").message.startswith("[NO_ROOM]")
    after = _run(tmp_path / "after")
    assert after == before
