"""recipes/step-7b*.yaml: the planner sections validate, and the checkpoint is required."""

from __future__ import annotations

from pathlib import Path

import pytest

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.recipe import load_recipe
from step_framework.stages import BuildContext

RECIPES = Path(__file__).resolve().parents[3] / "recipes"
REGISTRY = load_plugins().stages


def _planner_params(name: str, overrides=()):
    recipe = load_recipe(RECIPES / name, overrides).recipe
    spec = REGISTRY.get("planner", recipe.planner.type)
    return spec, spec.params.model_validate(recipe.planner.params)


def test_step_7b_extends_full_and_needs_a_checkpoint():
    recipe = load_recipe(RECIPES / "step-7b.yaml").recipe
    assert recipe.name == "step-7b" and recipe.marker_prompter.type == "som"
    spec, params = _planner_params("step-7b.yaml")
    assert spec.name == "qwen_vl" and params.prompt.use_cot and params.model == ""
    with pytest.raises(UserError, match=r"needs params\.model") as info:
        spec.build(params, BuildContext(seed=0))
    assert "planner.params.model=" in str(info.value)


def test_step_7b_takes_the_checkpoint_from_an_override(tiny_models):
    spec, params = _planner_params("step-7b.yaml", [f"planner.params.model={tiny_models.qwen_vl}"])
    planner = spec.build(params, BuildContext(seed=0))
    planner.close()


def test_served_recipe_uses_the_openai_planner():
    spec, params = _planner_params("step-7b-served.yaml")
    assert spec.name == "openai" and params.model == "step-7b" and params.api_key_env == "OPENAI_API_KEY"


@pytest.mark.parametrize("name", ["step-7b.yaml", "step-7b-served.yaml"])
def test_every_stage_of_the_recipe_validates(name):
    from step_framework.recipe import validate_stages

    loaded = validate_stages(load_recipe(RECIPES / name, ["planner.params.model=/models/STEP-7B"]), REGISTRY)
    assert loaded.recipe.environment.type == "sapien" and loaded.recipe.local_planner.type == "fmm"
