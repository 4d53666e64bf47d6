"""Every registered stage: default params validate, it is documented, it has the protocol's methods."""

from __future__ import annotations

import inspect
import typing

import pydantic
import pytest

from step_framework.kinds import CORE, KindRegistry
from step_framework.plugins import load_plugins
from step_framework.stages import STAGE_KINDS

PLUGINS = load_plugins()
SPECS = list(PLUGINS.stages)
#: A trainer's params are its whole recipe schema (a name and data have no defaults).
BUILT_WITH_DEFAULTS = [spec for spec in SPECS if spec.kind != "trainer"]
TRAINERS = [spec for spec in SPECS if spec.kind == "trainer"]


def _id(spec) -> str:
    return f"{spec.kind}:{spec.name}"


def test_some_default_stages_are_registered():
    assert SPECS, "no stage registered through the step_framework entry points"


@pytest.mark.parametrize("spec", BUILT_WITH_DEFAULTS, ids=_id)
def test_default_params_validate_and_round_trip(spec):
    params = spec.params()
    again = spec.params.model_validate(params.model_dump(mode="json"))
    assert again == params


@pytest.mark.parametrize("spec", SPECS, ids=_id)
def test_params_reject_unknown_fields(spec):
    with pytest.raises(pydantic.ValidationError):
        spec.params.model_validate({"surely_not_a_field": 1})


def _stage_class(spec) -> type:
    """The class a stage's factory builds: the factory itself, or its return annotation."""
    factory = spec.resolve_factory()
    if inspect.isclass(factory):
        return factory
    returned = inspect.get_annotations(factory).get("return")
    if isinstance(returned, str):
        returned = getattr(inspect.getmodule(factory), returned, None)
    assert inspect.isclass(returned), f"cannot tell which class {_id(spec)} builds: annotate the factory's return type"
    return returned


@pytest.mark.parametrize("spec", SPECS, ids=_id)
def test_stage_is_documented(spec):
    assert spec.summary, f"{_id(spec)} has no summary for `step-run plugins`"
    assert inspect.getdoc(spec.params), f"{spec.params.__name__} has no docstring"
    undocumented = [n for n, f in spec.params.model_fields.items() if not f.description]
    assert not undocumented, f"{spec.params.__name__} fields without a description: {undocumented}"
    cls = _stage_class(spec)
    assert cls.__doc__, f"{cls.__name__} ({_id(spec)}) has no docstring"


@pytest.mark.parametrize("spec", SPECS, ids=_id)
def test_stage_class_has_the_protocol_methods(spec):
    cls = _stage_class(spec)
    missing = [m for m in PLUGINS.stages.kinds.methods(spec.kind) if not callable(getattr(cls, m, None))]
    assert not missing, f"{cls.__name__} lacks {missing} of the {spec.kind} protocol"


def test_the_core_names_only_the_loops_kinds_and_the_data_plugin_declares_its_own():
    assert KindRegistry().names() == list(STAGE_KINDS)
    declared = {kind.name: kind.plugin for kind in PLUGINS.stages.kinds if kind.plugin != CORE}
    assert {name: declared.get(name) for name in ("teacher", "judge", "skill")} == dict.fromkeys(
        ("teacher", "judge", "skill"), "data")
    assert PLUGINS.stages.kinds.methods("teacher") == ["write"]


@pytest.mark.parametrize("spec", TRAINERS, ids=_id)
def test_a_trainer_recipe_names_its_trainer(spec):
    """step-train finds the trainer by the recipe's ``trainer:``; its schema must accept that name."""
    field = spec.params.model_fields.get("trainer")
    assert field is not None, f"{spec.params.__name__} has no trainer field"
    assert typing.get_args(field.annotation) == (spec.name,), f"{spec.params.__name__}.trainer must be Literal['{spec.name}']"
