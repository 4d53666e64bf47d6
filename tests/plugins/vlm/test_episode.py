"""Whole episodes through `step-run` with the qwen_vl planner on tiny checkpoints from disk.

The planner is the real qwen_vl stage (prompt building, processor, generate, parsing, token
counting). One test runs recipes/step-7b.yaml on the SAPIEN environment with the full
perception stack; the others use the suite's toy grid world (tests/toy) for speed.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

TOY_PLUGIN = Path(__file__).resolve().parents[2] / "toy" / "toy_plugin.py"
STEP_7B = Path(__file__).resolve().parents[3] / "recipes" / "step-7b.yaml"


@pytest.fixture(scope="module")
def scripted_qwen(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny Qwen2.5-VL whose greedy answer is scripted to reason, then stop."""
    from step_plugins.vlm import tiny

    return tiny.build_tiny_qwen_vl(
        tmp_path_factory.mktemp("scripted") / "qwen", answer="Thought: I am at the goal.\nDecision: stop"
    )


def _recipe(write_recipe, tmp_path: Path, model: Path, extra: str = "", max_steps: int = 4) -> Path:
    return write_recipe(
        "name: vlm-toy\n"
        "seed: 1\n"
        f'plugins: ["{TOY_PLUGIN}"]\n'
        "environment: {type: toy_grid, params: {episodes: 1, size: 5}}\n"
        f"planner: {{type: qwen_vl, params: {{model: '{model}', generation: {{max_new_tokens: 32}}}}}}\n"
        f"{extra}"
        f"run: {{out_dir: '{tmp_path / 'run'}', max_steps: {max_steps}}}\n"
    )


def _results(tmp_path: Path) -> list[dict]:
    return [json.loads(line) for line in (tmp_path / "run" / "results.jsonl").read_text().splitlines()]


def test_scripted_model_reasons_and_stops(run_step, write_recipe, tmp_path, scripted_qwen):
    done = run_step([str(_recipe(write_recipe, tmp_path, scripted_qwen)), "-q"], cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (result,) = _results(tmp_path)
    assert result["error"] is None
    assert result["stop_reason"] == "stop"
    assert result["planner_calls"] == 1 and result["parse_failures"] == 0
    assert result["tokens_in"] > 50 and result["tokens_out"] > 5
    assert result["planner_latency_ms"] > 0


def test_random_model_with_vlm_decomposer_runs_to_the_end(run_step, write_recipe, tmp_path, tiny_models):
    extra = "task_decomposer: {type: vlm}\n"  # borrows the planner's model
    recipe = _recipe(write_recipe, tmp_path, tiny_models.qwen_vl, extra=extra, max_steps=3)
    done = run_step([str(recipe), "-q"], cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (result,) = _results(tmp_path)
    assert result["error"] is None
    # a random model's noise mostly falls back (RotateLeft); a stray "left" or "stop" may parse
    assert result["stop_reason"] in {"max_steps", "stop", "subgoals_done"}
    assert result["steps"] <= 3
    assert 1 <= result["parse_failures"] <= result["planner_calls"]
    assert result["tokens_in"] > 50 * result["planner_calls"] and result["tokens_out"] > 0


def test_missing_checkpoint_fails_at_start_with_a_clear_message(run_step, write_recipe, tmp_path):
    recipe = _recipe(write_recipe, tmp_path, Path("unused"))
    recipe.write_text(recipe.read_text().replace("model: 'unused', ", ""))
    assert "model:" not in recipe.read_text()
    done = run_step([str(recipe), "-q"], cwd=tmp_path)
    assert done.returncode == 2
    assert "needs params.model" in done.stderr


def test_step_7b_on_sapien_walks_to_a_marker(run_step, tmp_path):
    """recipes/step-7b.yaml, one SAPIEN episode: 'Marker 1' is walked to through FMM."""
    from step_plugins.vlm import tiny

    model = tiny.build_tiny_qwen_vl(tmp_path / "qwen", answer="Thought: the floor ahead is free.\nDecision: Marker 1")
    overrides = [
        f"planner.params.model={model}", "planner.params.generation.max_new_tokens=32",
        "environment.params.width=160", "environment.params.height=120",
        "run.episodes=1", "run.max_steps=8", f"run.out_dir={tmp_path / 'run'}",
    ]
    done = run_step([str(STEP_7B), "-q", *overrides], cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    (result,) = _results(tmp_path)
    assert result["error"] is None
    assert result["planner_calls"] >= 1 and result["parse_failures"] == 0
    assert result["steps"] > 0 and result["path_length_m"] > 0  # the marker goal moved the agent
    assert result["tokens_in"] > 300 * result["planner_calls"]  # two images and the text
