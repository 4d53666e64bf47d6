"""The ``expert`` planner's factory: it needs the sapien environment, and says so to the user."""

from __future__ import annotations

from pathlib import Path

import pytest

from step_framework.cli import main
from step_framework.errors import UserError
from step_framework.stages import BuildContext
from step_plugins.sapien_env.expert_planner import ExpertPlanner, build

TOY_PLUGIN = Path(__file__).resolve().parents[2] / "toy" / "toy_plugin.py"


def test_expert_factory_builds_on_the_sapien_environment(env):
    assert isinstance(build(None, BuildContext(seed=0, stages={"environment": env})), ExpertPlanner)


def test_expert_factory_on_another_environment_is_a_user_error():
    context = BuildContext(seed=0, stages={"environment": object()}, stage_types={"environment": "toy_grid"})
    with pytest.raises(UserError) as info:
        build(None, context)
    assert info.value.message == "planner 'expert' needs the 'sapien' environment, got environment 'toy_grid' (object)"
    assert "environment: {type: sapien}" in info.value.hint


def test_a_recipe_pairing_the_expert_with_another_environment_exits_2(write_recipe, tmp_path, capsys):
    path = write_recipe(
        f'name: mismatch\nplugins: ["{TOY_PLUGIN}"]\nenvironment: {{type: toy_grid}}\nplanner: {{type: expert}}\n'
        f"run: {{out_dir: '{tmp_path / 'runs'}'}}\n"
    )
    assert main([str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "error: planner 'expert' needs the 'sapien' environment, got environment 'toy_grid'" in err
    assert "hint: use `environment: {type: sapien}`" in err and "Traceback" not in err
    assert not (tmp_path / "runs" / "results.jsonl").exists()
