"""Every recipe shipped in recipes/ resolves and validates (stage params included) with its command."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from step_framework import cli
from step_plugins.data import cli as data_cli
from step_plugins.learning import train_cli

RECIPES = Path(__file__).resolve().parents[1] / "recipes"
COMMANDS = {"": cli.main, "data": data_cli.main, "train": train_cli.main}
SHIPPED = [p for folder in COMMANDS for p in sorted((RECIPES / folder).glob("*.yaml"))]


def test_the_recipe_folders_hold_recipes():
    assert {"full.yaml", "heuristic.yaml", "full-learned.yaml"} <= {p.name for p in SHIPPED}
    assert (RECIPES / "train" / "step-lite.yaml") in SHIPPED


@pytest.mark.parametrize("recipe", SHIPPED, ids=lambda p: str(p.relative_to(RECIPES)))
def test_a_shipped_recipe_validates(recipe):
    main = COMMANDS["" if recipe.parent == RECIPES else recipe.parent.name]
    extra = ["model=/models/none", "data.datasets=[data/none]"] if recipe.name in ("tiny.yaml",) else []
    out, err = io.StringIO(), io.StringIO()
    assert main([str(recipe), *extra, "--print-recipe"], out=out, err=err) == 0, err.getvalue()
    assert "name:" in out.getvalue()
