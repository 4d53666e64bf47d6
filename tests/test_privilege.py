"""Ground truth reaches only stages registered as privileged, through no side door; runs name the oracle
settings they use."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from step_framework.errors import UserError
from step_framework.importing import import_module_or_file
from step_framework.plugins import load_plugins
from step_framework.registry import PublicCatalogue, StageRegistry
from step_framework.runner import prepare, run_file
from step_framework.types import Episode, EpisodeSpec, public_seed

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
    assert prepare(root / "heuristic.yaml")[1].recipe.oracle == ["segmentation"]
    assert prepare(root / "oracle-goal.yaml")[1].recipe.oracle == ["segmentation", "goal"]
    assert prepare(root / "noisy-seg.yaml")[1].recipe.oracle == ["segmentation (noisy)"]
    assert prepare(root / "expert.yaml")[1].recipe.oracle == ["expert"]


# --------------------------------------------------------------------------- the side doors

VAULT = TOY / "vault_plugin.py"


def _burgle(tmp_path: Path, layout_seed: int = 17, decomposer: str | None = None) -> dict[str, object]:
    """Run the burglar in the vault made from ``layout_seed``; what it reached."""
    recipe = {"name": "heist", "plugins": [str(VAULT)], "planner": {"type": "burglar"},
              "environment": {"type": "vault", "params": {"layout_seed": layout_seed}},
              "task_decomposer": {"type": decomposer} if decomposer else None,
              "run": {"out_dir": str(tmp_path / f"heist-{layout_seed}-{decomposer}")}}
    path = tmp_path / "heist.yaml"
    path.write_text(yaml.safe_dump(recipe))
    vault = import_module_or_file(str(VAULT))
    vault.LOOT.clear()
    outcome = run_file(path, show_progress=False)
    return {**vault.LOOT, "results": [json.loads(line) for line in (outcome.run_dir / "results.jsonl").read_text().splitlines()]}


def test_a_factory_sees_its_own_params_and_those_it_declares_never_the_environments(tmp_path):
    loot = _burgle(tmp_path, decomposer="accomplice")
    assert loot["stage_params"] == ["planner"]
    assert loot["accomplice_params"] == ["planner", "task_decomposer"]  # it declared reads=("planner",)
    assert loot["settings"] == {"rotate_step_deg": 30.0}  # what the environment makes public instead
    registry = StageRegistry()
    with pytest.raises(UserError, match="only privileged stages may read the environment's params"):
        registry.add("planner", "fence", lambda p, c: None, reads=("environment",))
    registry.add("planner", "oracle_fence", lambda p, c: None, reads=("environment",), privileged=True)


def test_the_public_catalogue_reaches_no_environment_by_any_attribute(tmp_path):
    loot = _burgle(tmp_path)
    assert "only privileged stages may build an environment" in loot["built_environment"]
    assert loot["secrets"] == []  # nothing reachable from its context: no registry, spec or params of the vault
    plugins = load_plugins([str(VAULT), str(TOY / "peek_plugin.py")])
    catalogue = PublicCatalogue(plugins.stages)
    assert not hasattr(catalogue, "__dict__")
    vault = import_module_or_file(str(VAULT))
    assert vault._secrets(vault.reachable(catalogue)) == []
    assert vault._secrets(vault.reachable(plugins.stages)) != []  # the walk does find them in the full registry
    with pytest.raises(UserError, match="only privileged stages may build the privileged planner 'peek_privileged'"):
        catalogue.get("planner", "peek_privileged")
    assert catalogue.get("planner", "burglar").name == "burglar"


def test_the_public_episode_carries_no_generator_seed(tmp_path):
    first, second = _burgle(tmp_path, 17), _burgle(tmp_path, 18)
    spec = EpisodeSpec("vault-0", "objectnav", "Find the gold.", seed=17 * 1_000_003, scene_id="layout-17")
    kind, seed, scene = first["episode"]
    assert kind == "Episode" and first["episode_secrets"] == []
    assert seed == public_seed("vault-0") != spec.seed  # from the public id alone
    assert "layout" not in scene and not scene.endswith("17") and scene == spec.public().scene_id
    assert second["episode"][2] != scene  # it still tells scenes apart
    # nothing the stage sees, its seed and the global generators included, depends on the layout seed
    assert (second["episode"][1], second["draws"]) == (seed, first["draws"])


def test_observation_info_reaches_a_stage_only_as_the_keys_the_environment_declares(tmp_path):
    loot = _burgle(tmp_path)
    assert loot["info"] == ["light"]  # not gold_at
    assert loot["results"][0]["extra"]["target_room"] == "Strongroom"  # the environment's goal facts are kept
