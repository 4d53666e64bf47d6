"""Registration and parameter validation."""

from __future__ import annotations

import pydantic
import pytest

from step_framework.plugins import load_plugins
from step_plugins.sapien_env.params import SapienEnvParams


def test_stages_are_registered():
    stages = load_plugins().stages
    env = stages.get("environment", "sapien")
    assert env.params is SapienEnvParams
    assert isinstance(env.factory, str) and stages.get("planner", "expert")


@pytest.mark.parametrize(
    "bad",
    [{"pitch": 20}, {"pitch": 75}, {"rotate_step_deg": 40}, {"task_types": ["fly"]}, {"rooms_min": 3, "rooms_max": 2},
     {"split": "test"}, {"width": 8}, {"colour": "red"}],
)
def test_bad_params_are_clear_validation_errors(bad):
    with pytest.raises(pydantic.ValidationError):
        SapienEnvParams.model_validate(bad)


def test_params_have_descriptions():
    for name, field in SapienEnvParams.model_fields.items():
        assert field.description, name


def test_every_param_is_documented_in_docs_environment_md():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[3] / "docs" / "environment.md").read_text()
    missing = [name for name in SapienEnvParams.model_fields if f"`{name}`" not in text]
    assert not missing, f"docs/environment.md does not document: {missing}"
