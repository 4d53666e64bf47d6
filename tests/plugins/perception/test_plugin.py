"""Registration, params validation and documentation of the perception stages."""

import pathlib
import subprocess
import sys

import pydantic
import pytest

from step_framework.plugins import load_plugins
from step_framework.stages import STAGE_PROTOCOLS, BuildContext
from step_plugins.perception import params as perception_params

STAGES = {
    ("segmenter", "gt"): {"categories": ["Floor", "Apple"]},
    ("segmenter", "noisy"): {"base_params": {"categories": ["Floor", "Apple"]}},
    ("marker_prompter", "som"): {},
    ("mapper", "voxel"): {},
    ("map_renderer", "asm"): {},
}
DOC = pathlib.Path(__file__).parents[3] / "docs" / "perception.md"


@pytest.mark.parametrize("kind,name", list(STAGES))
def test_registered_buildable_and_protocol_conformant(kind, name):
    registry = load_plugins().stages
    spec = registry.get(kind, name)
    assert spec.plugin == "perception" and spec.summary
    stage = spec.build(spec.params.model_validate(STAGES[kind, name]), BuildContext(seed=0, registry=registry))
    assert isinstance(stage, STAGE_PROTOCOLS[kind])
    with pytest.raises(pydantic.ValidationError):
        spec.params.model_validate({"no_such_param": 1})


def test_registration_imports_nothing_heavy():
    code = (
        "import sys; from step_framework.registry import StageRegistry; "
        "from step_plugins.perception import plugin; plugin.step_register_stages(StageRegistry()); "
        "print(sorted(m for m in ('cv2', 'sapien', 'torch', 'transformers') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize(
    "model", [perception_params.GtParams, perception_params.NoisyParams, perception_params.SomParams,
              perception_params.VoxelParams, perception_params.AsmParams]
)
def test_every_param_is_described_and_documented(model):
    text = DOC.read_text()
    for name, field in model.model_fields.items():
        assert field.description, f"{model.__name__}.{name} has no description"
        assert f"| `{name}` |" in text, f"{model.__name__}.{name} is missing from docs/perception.md"
        default = field.default_factory() if field.default_factory else field.default
        assert f"| `{name}` | `{default}` |" in text, f"{model.__name__}.{name}: default in the docs is stale"
