"""step-data recipes with a mistake exit 2 naming the file and field, without a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[3] / "recipes" / "data"


@pytest.mark.parametrize(
    ("recipe", "override", "words"),
    [
        ("stepcot.yaml", "planner.type=heuristic", "not a privileged expert"),
        ("stepcot.yaml", "task_decomposer={type: rules}", "step-data follows the episode's ground-truth"),
        ("stepcot.yaml", "data.teacher.type=tempalte", "data.teacher.type"),
        ("stepcot.yaml", "data.lookahead=0", "data.lookahead"),
        ("stepcot.yaml", "data.skills=[{type: pose, params: {every: 0}}]", "data.skills.0.params.every"),
        ("dagger.yaml", "planner.type=expert", "planner.type: in an on-policy round (data.onpolicy)"),
        ("dagger.yaml", "task_decomposer=null", "so the loop needs a decomposer"),
        ("dagger.yaml", "task_decomposer={type: rulez}", "task_decomposer.type"),
        ("dagger.yaml", "local_planner=null", "local_planner: the view shows markers but no local planner"),
        ("dagger.yaml", "data.onpolicy.explorer.type=expert", "data.onpolicy.explorer.type: 'expert' is privileged"),
        ("dagger.yaml", "data.onpolicy.explorer.type=heuristc", "data.onpolicy.explorer.type"),
        ("dagger.yaml", "data.onpolicy.explorer.params={navigat: false}", "data.onpolicy.explorer.params"),
        ("dagger.yaml", "data.onpolicy.beta={values: [1.0]}", "round 1 needs one more"),
        ("dagger.yaml", "data.onpolicy.beta.base=1.5", "data.onpolicy.beta.base"),
        ("dagger.yaml", "data.onpolicy.mix=decision", "data.onpolicy.mix"),
    ],
)
def test_recipe_mistakes_exit_2_naming_the_field(recipe, override, words, step_data):
    code, _, err = step_data(DATA / recipe, [override, "--print-recipe"])
    assert code == 2 and words in err, err
    assert "Traceback" not in err
