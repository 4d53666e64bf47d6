"""Stage kinds: the loop's eight come from the core, others are declared through step_register_kinds."""

from __future__ import annotations

import pytest

from step_framework.errors import UserError
from step_framework.kinds import CORE, KindRegistry
from step_framework.registry import StageRegistry
from step_framework.stages import STAGE_KINDS, Planner


def _declaring(plugin: str = "learning") -> KindRegistry:
    kinds = KindRegistry()
    kinds.current_plugin = plugin
    return kinds


def test_the_loops_kinds_come_with_their_protocol_methods_and_summary():
    kinds = KindRegistry()
    assert kinds.names() == list(STAGE_KINDS)
    planner = kinds.get("planner")
    assert planner.plugin == CORE and planner.methods == ("decide", "reset")
    assert planner.summary == Planner.__doc__.splitlines()[0]


def test_a_declared_kind_is_accepted_by_the_stage_registry():
    """What a plugin's step_register_kinds does, and what registry.add then takes."""
    kinds = _declaring()
    kinds.add("trainer", ("train",), summary="fits a model to a dataset")
    assert kinds.get("trainer").plugin == "learning" and kinds.names()[-1] == "trainer"
    registry = StageRegistry(kinds)
    registry.add("trainer", "vlm", "some.module:Trainer", summary="fine-tunes a VLM")
    assert registry.get("trainer", "vlm").factory == "some.module:Trainer"
    assert registry.names("trainer") == ["vlm"]


def test_an_undeclared_kind_is_refused_with_the_kinds_and_the_hook():
    with pytest.raises(UserError) as info:
        StageRegistry().add("trainer", "vlm", "some.module:Trainer")
    assert "unknown kind 'trainer' (no installed plugin declares it)" in info.value.message
    assert "kinds are: environment, " in info.value.hint and "step_register_kinds" in info.value.hint


def test_a_misspelt_kind_gets_a_suggestion():
    with pytest.raises(UserError) as info:
        KindRegistry().get("planer")
    assert info.value.hint.startswith("did you mean 'planner'?")


@pytest.mark.parametrize(
    ("name", "methods", "summary", "said"),
    [
        ("planner", ("decide",), "plans", "which the episode loop has"),
        ("Trainer", ("train",), "fits", "a lower-case identifier"),
        ("trainer", (), "fits", "with methods ()"),
        ("trainer", ("train",), "", "without a one-line summary"),
    ],
)
def test_a_bad_declaration_names_the_plugin_and_the_kind(name, methods, summary, said):
    with pytest.raises(UserError) as info:
        _declaring().add(name, methods, summary=summary)
    assert info.value.message.startswith(f"plugin learning declares kind '{name}'") and said in info.value.message
