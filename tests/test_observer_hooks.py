"""Life-cycle hooks (step_run_start … step_run_end) and pluggable metrics (step_compute_metrics)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from step_framework.errors import UserError
from step_framework.runner import run_file

OBSERVER = Path(__file__).parent / "toy" / "observer_plugin.py"
CLASH = Path(__file__).parent / "toy" / "clashing_metric_plugin.py"


def _events(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_observer_hooks_fire_in_order(toy_recipe, tmp_path, monkeypatch):
    log = tmp_path / "events.jsonl"
    monkeypatch.setenv("STEP_TEST_OBSERVER_LOG", str(log))
    path = toy_recipe(env_params="{episodes: 2}")
    outcome = run_file(path, [f"plugins=['{Path(__file__).parent / 'toy' / 'toy_plugin.py'}', '{OBSERVER}']"], show_progress=False)
    events = _events(log)
    kinds = [e["event"] for e in events]
    # step_run_start, then per episode: step_episode_start, step_after_decision / step_after_action, step_episode_end
    assert kinds[0] == "run_start" and kinds[-1] == "run_end"
    first_end = kinds.index("episode_end")
    assert kinds[1] == "episode_start"
    middle = kinds[2:first_end]
    assert middle and set(middle) <= {"after_decision", "after_action"}
    decisions = [e for e in events[:first_end] if e["event"] == "after_decision"]
    actions = [e for e in events[:first_end] if e["event"] == "after_action"]
    assert len(decisions) == outcome.results[0].planner_calls
    assert len(actions) == outcome.results[0].steps
    assert decisions[-1]["decision"] == "stop"
    assert all(r.extra["observed"] is True for r in outcome.results)
    assert events[-1]["episodes"] == 2


def test_workers_call_run_start_in_each_process(toy_recipe, tmp_path, monkeypatch):
    log = tmp_path / "events.jsonl"
    monkeypatch.setenv("STEP_TEST_OBSERVER_LOG", str(log))
    path = toy_recipe(env_params="{episodes: 4}")
    toy = Path(__file__).parent / "toy" / "toy_plugin.py"
    run_file(path, [f"plugins=['{toy}', '{OBSERVER}']", "run.workers=2"], show_progress=False)
    starts = [e for e in _events(log) if e["event"] == "run_start"]
    assert sorted(e["worker"] for e in starts) == [0, 1, 2]  # the main process, then each worker
    assert len({e["pid"] for e in starts}) == 3


def test_plugin_metrics_are_merged_overall_and_per_task_type(toy_recipe, tmp_path, monkeypatch):
    monkeypatch.setenv("STEP_TEST_OBSERVER_LOG", str(tmp_path / "e.jsonl"))
    toy = Path(__file__).parent / "toy" / "toy_plugin.py"
    outcome = run_file(toy_recipe(), [f"plugins=['{toy}', '{OBSERVER}']"], show_progress=False)
    expected = sum(r.path_length_m for r in outcome.results) / len(outcome.results)
    assert outcome.metrics["mean_path_m"] == pytest.approx(expected)
    assert "mean_path_m" in outcome.metrics["by_task_type"]["reach"]
    metrics_file = json.loads((outcome.run_dir / "metrics.json").read_text())
    assert metrics_file["mean_path_m"] == pytest.approx(expected)


def test_colliding_metric_keys_name_both_plugins(toy_recipe):
    toy = Path(__file__).parent / "toy" / "toy_plugin.py"
    with pytest.raises(UserError, match="'sr' is computed by both"):
        run_file(toy_recipe(), [f"plugins=['{toy}', '{CLASH}']"], show_progress=False)
