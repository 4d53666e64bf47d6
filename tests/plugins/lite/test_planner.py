"""The step_lite planner in the loop: real SAPIEN episodes through step-run's runner."""

from __future__ import annotations

from pathlib import Path

import pytest

from step_framework.errors import UserError
from step_framework.runner import run_file
from step_plugins.lite.weights import load, sha256

ROOT = Path(__file__).resolve().parents[3]
SMALL = ["environment.params.split=custom", "environment.params.seed_start=4242", "environment.params.episodes=1",
         "environment.params.rooms_max=2", "environment.params.task_types=[pick_and_place_simple]",
         "run.episodes=1", "run.max_steps=40"]


def test_full_learned_runs_a_sapien_episode_with_trained_weights(lite_weights, tmp_path):
    outcome = run_file(ROOT / "recipes" / "full-learned.yaml", [
        *SMALL, f"environment.params.episodes_dir={tmp_path / 'episodes'}", f"run.out_dir={tmp_path / 'run'}",
        f"planner.params.weights={lite_weights}", f"planner.params.sha256={sha256(lite_weights)}"],
        show_progress=False)
    [result] = outcome.results
    assert result.error is None, result.error
    assert result.planner_calls > 0 and result.planner_latency_ms > 0


def test_weights_whose_hash_differs_are_refused_naming_the_field(lite_weights):
    with pytest.raises(UserError, match="planner.params.weights.*SHA-256"):
        load(lite_weights, "0" * 64)


def test_a_file_that_is_not_step_lite_weights_is_refused(tmp_path):
    bogus = tmp_path / "w.safetensors"
    bogus.write_bytes(b"not safetensors")
    with pytest.raises(UserError, match="not a STEP-lite weights file"):
        load(bogus)
    with pytest.raises(UserError, match="no STEP-lite weights"):
        load(tmp_path / "missing.safetensors")
