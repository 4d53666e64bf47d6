"""Ground truth reaches only stages registered as privileged; runs name the oracle settings they use."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from step_framework.importing import import_module_or_file
from step_framework.runner import prepare, run_file
from step_framework.types import Episode, EpisodeSpec

TOY = Path(__file__).parent / "toy"
GROUND_TRUTH = ("task_type", "subgoals", "expert_length", "shortest_path_m", "info")


def _recipe(tmp_path: Path, planner: str) -> Path:
    """The box world (its observations carry simulator instance ids) with gt segmentation."""
    recipe = {"name": "peek", "plugins": [str(TOY / "box_world.py"), str(TOY / "peek_plugin.py")],
              "environment": {"type": "box_world", "params": {"episodes": 2}}, "segmenter": {"type": "gt"},
              "planner": {"type": planner}, "run": {"out_dir": str(tmp_path / "run")}}
    path = tmp_path / "peek.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return path


def _seen(tmp_path: Path, planner: str) -> list[tuple[str, object]]:
    peek = import_module_or_file(str(TOY / "peek_plugin.py"))  # the module the recipe's plugins: loads
    peek.SEEN.clear()
    run_file(_recipe(tmp_path, planner), show_progress=False)
    return list(peek.SEEN)


def test_a_plain_planner_has_no_path_to_the_ground_truth(tmp_path):
    seen = _seen(tmp_path, "peek")
    assert seen[:2] == [("peek.build", []), ("peek.can_build_environment", False)]  # no environment for it
    seen = seen[1:]
    assert [ids for where, ids in seen if where == "peek.ground_truth_ids"] == [False, False]
    episodes = [(where, episode) for where, episode in seen[1:] if where != "peek.ground_truth_ids"]
    assert {where for where, _ in episodes} == {"peek.reset", "peek.decide"}
    for _, episode in episodes:
        assert type(episode) is Episode
        for name in GROUND_TRUTH:
            with pytest.raises(AttributeError):
                getattr(episode, name)
        assert episode.instruction == "Put the box on the workbench."


def test_a_privileged_planner_gets_the_whole_record(tmp_path):
    seen = _seen(tmp_path, "peek_privileged")
    assert seen[:2] == [("privileged.build", ["environment", "segmenter"]), ("privileged.can_build_environment", True)]
    seen = seen[1:]
    assert [ids for where, ids in seen if where == "privileged.ground_truth_ids"] == [True, True]
    assert all(isinstance(episode, EpisodeSpec) for where, episode in seen[1:] if where != "privileged.ground_truth_ids")


@pytest.mark.parametrize(("planner", "name"), [("peek", "peek"), ("peek_privileged", "privileged")])
def test_only_privileged_factories_get_the_held_out_phrases(tmp_path, planner, name):
    peek = import_module_or_file(str(TOY / "peek_plugin.py"))
    peek.VOCABULARIES.clear()
    _seen(tmp_path, planner)
    whole = import_module_or_file(str(TOY / "box_world.py")).VOCABULARY
    got = peek.VOCABULARIES[name]
    assert whole.held_out == {"packing case"} and "packing case" in whole.phrases
    if planner == "peek_privileged":
        assert got == whole
    else:
        assert got == whole.public() and got != whole
        assert "packing case" not in got.phrases and "packing case" not in got.plurals and not got.held_out
        assert got.phrases["box"] == "Crate" and got.categories == whole.categories


def test_runs_list_their_oracle_settings(tmp_path):
    _, plain = prepare(_recipe(tmp_path, "peek"))
    _, oracle = prepare(_recipe(tmp_path, "peek_privileged"))
    assert plain.recipe.oracle == ["segmentation"] and oracle.recipe.oracle == ["segmentation", "peeking"]
    outcome = run_file(_recipe(tmp_path, "peek_privileged"), show_progress=False)
    assert json.loads((outcome.run_dir / "metrics.json").read_text())["oracle"] == ["segmentation", "peeking"]
    assert yaml.safe_load((outcome.run_dir / "recipe.yaml").read_text())["oracle"] == ["segmentation", "peeking"]


def test_the_default_recipes_name_their_oracles():
    root = Path(__file__).parents[1] / "recipes"
    assert prepare(root / "full.yaml")[1].recipe.oracle == ["segmentation"]
    assert prepare(root / "oracle-goal.yaml")[1].recipe.oracle == ["segmentation", "goal"]
    assert prepare(root / "noisy-seg.yaml")[1].recipe.oracle == ["segmentation (noisy)"]
    assert prepare(root / "expert.yaml")[1].recipe.oracle == ["expert"]
