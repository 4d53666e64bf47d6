"""Recipe loading: extends chains, deep merge, overrides, and every user error → exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from step_framework.cli import main
from step_framework.errors import UserError
from step_framework.recipe import load_recipe, parse_override

BASE = """
name: base
seed: 1
environment: {type: toy_grid, params: {episodes: 4, size: 6}}
segmenter: {type: seg_a, params: {threshold: 0.5, classes: [a, b]}}
planner: {type: toy_greedy}
run: {max_steps: 50}
"""


def test_extends_deep_merges_mappings_and_replaces_the_rest(write_recipe):
    write_recipe(BASE, "base.yaml")
    child = write_recipe(
        """
        extends: base.yaml
        name: child
        environment: {params: {size: 9}}
        segmenter: {params: {classes: [c]}}
        run: {episodes: 2}
        """,
        "child.yaml",
    )
    recipe = load_recipe(child).recipe
    assert recipe.name == "child"
    assert recipe.seed == 1
    assert recipe.environment.params == {"episodes": 4, "size": 9}
    assert recipe.segmenter.params == {"threshold": 0.5, "classes": ["c"]}
    assert (recipe.run.max_steps, recipe.run.episodes) == (50, 2)


def test_extends_chain_and_list_apply_in_order(write_recipe):
    write_recipe(BASE, "configs/base.yaml")
    write_recipe("extends: base.yaml\nseed: 2\nrun: {max_steps: 70}\n", "configs/mid.yaml")
    write_recipe("seed: 5\nplanner: {params: {detour_probability: 0.1}}\n", "other.yaml")
    top = write_recipe("extends: [configs/mid.yaml, other.yaml]\nname: top\n", "top.yaml")
    recipe = load_recipe(top).recipe
    assert recipe.seed == 5  # the later parent wins
    assert recipe.run.max_steps == 70
    assert recipe.planner.params == {"detour_probability": 0.1}
    assert recipe.planner.type == "toy_greedy"


def test_null_turns_a_stage_off(write_recipe):
    write_recipe(BASE, "base.yaml")
    child = write_recipe("extends: base.yaml\nsegmenter: null\n", "child.yaml")
    assert load_recipe(child).recipe.segmenter is None


def test_overrides_parse_yaml_values_and_create_keys(write_recipe):
    path = write_recipe(BASE, "base.yaml")
    recipe = load_recipe(
        path,
        ["planner.type=expert", "run.episodes=5", "run.out_dir=runs/try", "mapper.type=voxel", "segmenter.params.classes=[x, y]"],
    ).recipe
    assert recipe.planner.type == "expert"
    assert recipe.run.episodes == 5 and recipe.run.out_dir == "runs/try"
    assert recipe.mapper.type == "voxel"
    assert recipe.segmenter.params["classes"] == ["x", "y"]


def test_parse_override_values():
    assert parse_override("a.b=0.25") == (("a", "b"), 0.25)
    assert parse_override("a=null") == (("a",), None)
    assert parse_override("a={x: 1}") == (("a",), {"x": 1})
    assert parse_override("a=") == (("a",), None)


def _cli_error(args: list[str], capsys) -> str:
    code = main(args)
    captured = capsys.readouterr()
    assert code == 2, captured
    assert "Traceback" not in captured.err
    return captured.err


def test_unknown_field_names_file_and_key_path(write_recipe, capsys):
    path = write_recipe(BASE + "planer: {type: x}\n")
    err = _cli_error([str(path), "--print-recipe"], capsys)
    assert str(path.resolve()) in err and "planer: unknown field" in err


def test_unknown_field_inside_run_is_attributed_to_the_parent_that_set_it(write_recipe, capsys):
    base = write_recipe(BASE.replace("run: {max_steps: 50}", "run: {max_stesp: 50}"), "base.yaml")
    child = write_recipe("extends: base.yaml\nname: c\n", "child.yaml")
    err = _cli_error([str(child), "--print-recipe"], capsys)
    assert f"{base.resolve()}: run.max_stesp: unknown field" in err


def test_mistyped_field(write_recipe, capsys):
    path = write_recipe(BASE)
    err = _cli_error([str(path), "run.episodes=many", "--print-recipe"], capsys)
    assert "run.episodes" in err and "'many'" in err and "command-line override" in err


def test_missing_required_stage(write_recipe, capsys):
    path = write_recipe("name: x\nenvironment: {type: toy_grid}\n")
    err = _cli_error([str(path), "--print-recipe"], capsys)
    assert "planner: required field is missing" in err


def test_missing_extends_file(write_recipe, capsys):
    path = write_recipe("extends: nowhere.yaml\n" + BASE)
    err = _cli_error([str(path)], capsys)
    assert "not found" in err and "nowhere.yaml" in err and str(path.resolve()) in err


def test_cyclic_extends(write_recipe, capsys):
    write_recipe("extends: b.yaml\n" + BASE, "a.yaml")
    b = write_recipe("extends: a.yaml\n", "b.yaml")
    err = _cli_error([str(b)], capsys)
    assert "cyclic extends" in err and "a.yaml" in err and "b.yaml" in err


@pytest.mark.parametrize("override", ["runepisodes", "=3", "run..episodes=3", "run.episodes=[1, 2"])
def test_bad_override_syntax(write_recipe, capsys, override):
    path = write_recipe(BASE)
    err = _cli_error([str(path), override], capsys)
    assert "bad override" in err and override in err


def test_override_through_a_scalar(write_recipe, capsys):
    path = write_recipe(BASE)
    err = _cli_error([str(path), "seed.value=3"], capsys)
    assert "seed is 1, not a mapping" in err


def test_unreadable_yaml_names_line(write_recipe, capsys):
    path = write_recipe("name: x\nenvironment: {type: toy_grid\nplanner: [\n")
    err = _cli_error([str(path)], capsys)
    assert str(path.resolve()) in err and "not valid YAML" in err and ":3:" in err


def test_recipe_must_be_a_mapping(write_recipe, capsys):
    path = write_recipe("- a\n- b\n")
    err = _cli_error([str(path)], capsys)
    assert "must be a mapping" in err


def test_missing_recipe_file(tmp_path, capsys):
    err = _cli_error([str(tmp_path / "nope.yaml")], capsys)
    assert "recipe file not found" in err


def test_unknown_stage_name_suggests_the_close_one(toy_recipe, capsys):
    path = toy_recipe()
    err = _cli_error([str(path), "planner.type=toy_gredy", "--print-recipe"], capsys)
    assert "unknown planner 'toy_gredy'" in err and "did you mean 'toy_greedy'" in err
    assert "command-line override 'planner.type=toy_gredy'" in err


def test_stage_params_are_validated_against_the_stage_model(toy_recipe, capsys):
    path = toy_recipe(env_params="{size: two}")
    err = _cli_error([str(path), "--print-recipe"], capsys)
    assert "environment.params.size" in err and "'two'" in err
    path = toy_recipe(planner_params="{detour: 1}")
    err = _cli_error([str(path), "--print-recipe"], capsys)
    assert "planner.params.detour: unknown field" in err


def test_print_recipe_fills_defaults_and_round_trips(toy_recipe, capsys, tmp_path):
    path = toy_recipe()
    assert main([str(path), "--print-recipe", "run.episodes=2"]) == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["environment"]["params"]["size"] == 6  # default filled in
    assert printed["run"]["episodes"] == 2
    again = tmp_path / "again.yaml"
    again.write_text(yaml.safe_dump(printed))
    assert main([str(again), "--print-recipe"]) == 0
    assert yaml.safe_load(capsys.readouterr().out) == printed


def test_user_error_str_includes_hint():
    assert "hint: do this" in str(UserError("bad", hint="do this"))


def test_a_new_stage_type_starts_from_no_params(write_recipe):
    write_recipe(BASE, "base.yaml")
    child = write_recipe("extends: base.yaml\nsegmenter: {type: seg_b}\n", "child.yaml")
    assert load_recipe(child).recipe.segmenter.params == {}
    base = write_recipe(BASE, "again.yaml")
    assert load_recipe(base, ["segmenter.type=seg_c"]).recipe.segmenter.params == {}
    assert load_recipe(base, ["segmenter.type=seg_a"]).recipe.segmenter.params["threshold"] == 0.5
    kept = load_recipe(base, ["segmenter.type=seg_c", "segmenter.params.depth=2"]).recipe.segmenter
    assert (kept.type, kept.params) == ("seg_c", {"depth": 2})


def test_a_mapping_override_merges_like_extends(write_recipe):
    path = write_recipe(BASE)
    recipe = load_recipe(path, ["run={episodes: 2}", "environment={params: {size: 8}}"]).recipe
    assert (recipe.run.episodes, recipe.run.max_steps) == (2, 50)
    assert recipe.environment.params == {"episodes": 4, "size": 8}


def test_keys_created_by_an_override_are_blamed_on_it(write_recipe, capsys):
    path = write_recipe(BASE)
    err = _cli_error([str(path), "planner.parms.x=1", "--print-recipe"], capsys)
    assert "command-line override 'planner.parms.x=1': planner.parms: unknown field" in err


def test_a_key_given_twice_is_an_error(write_recipe, capsys):
    path = write_recipe(BASE + "seed: 2\n")
    err = _cli_error([str(path)], capsys)
    assert "'seed' is given twice" in err and ":7:" in err


def test_a_recursive_alias_is_an_error(write_recipe, capsys):
    path = write_recipe("name: x\nfoo: &a {b: *a}\n")
    err = _cli_error([str(path)], capsys)
    assert "recursive" in err and ":2:" in err


def test_a_folder_is_not_a_recipe(tmp_path, capsys):
    err = _cli_error([str(tmp_path)], capsys)
    assert "is a folder" in err
