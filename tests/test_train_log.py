"""A training run's folder, log and progress line (shared by every step-train trainer)."""

from __future__ import annotations

import io
import json

import pytest
import yaml

from step_framework.errors import UserError
from step_framework.folder_lock import FolderBusy
from step_framework.recipe import LoadedRecipe, Recipe
from step_framework.train_log import StepProgress, TrainFolder, TrainLog


def _loaded(tmp_path) -> LoadedRecipe:
    return LoadedRecipe(Recipe.model_validate({"name": "t", "environment": {"type": "x"}, "planner": {"type": "y"}}),
                        tmp_path / "r.yaml")


def test_start_writes_the_recipe_and_provenance_as_a_run_does(tmp_path):
    folder = TrainFolder(tmp_path / "run")
    loaded = _loaded(tmp_path)
    folder.start(loaded, ["step-train", "r.yaml"])
    assert yaml.safe_load((folder.path / "recipe.yaml").read_text()) == loaded.to_dict()
    assert json.loads((folder.path / "provenance.json").read_text())["command"] == ["step-train", "r.yaml"]


def test_a_folder_with_a_log_is_refused_naming_out_dir_and_cleared_by_overwrite(tmp_path):
    folder = TrainFolder(tmp_path / "run", outputs=("checkpoints", "model.bin"))
    folder.start(_loaded(tmp_path), [])
    TrainLog(folder.results_path).append({"kind": "train", "step": 1, "loss": 1.0})
    (folder.path / "checkpoints").mkdir()
    (folder.path / "model.bin").write_bytes(b"w")
    with pytest.raises(UserError) as error:
        folder.start(_loaded(tmp_path), [])
    assert "out_dir=" in error.value.hint and "run.out_dir" not in error.value.hint
    folder.start(_loaded(tmp_path), [], overwrite=True)
    assert not folder.has_results() and not (folder.path / "checkpoints").exists()
    assert not (folder.path / "model.bin").exists() and (folder.path / "recipe.yaml").exists()


def test_a_folder_another_trainer_writes_is_refused_naming_it(tmp_path, hold_folder):
    holder = hold_folder(tmp_path / "run")
    with pytest.raises(FolderBusy) as refused:
        TrainFolder(tmp_path / "run").start(_loaded(tmp_path), ["step-train"])
    assert f"holder pid {holder.pid}" in refused.value.message and "out_dir=" in refused.value.hint
    assert not (tmp_path / "run" / "recipe.yaml").exists()


def test_keep_until_drops_what_a_killed_run_logged_past_its_checkpoint(tmp_path):
    log = TrainLog(tmp_path / "train.jsonl")
    for step in (1, 2, 3):
        log.append({"kind": "train", "step": step, "loss": float(step)})
    log.append({"kind": "eval", "step": 3, "loss": 0.5})
    log.keep_until(2)
    assert [line["step"] for line in log.lines()] == [1, 2]


def test_the_progress_line_shows_the_step_and_an_eta_in_the_shared_clock_format():
    stream = io.StringIO()
    progress = StepProgress(10, 0, stream=stream)
    progress.update(5, 1.2345, 1000.0, 1e-3)
    line = stream.getvalue()
    assert "step 5/10 loss 1.2345" in line and "elapsed 00:00 ETA 00:00" in line
