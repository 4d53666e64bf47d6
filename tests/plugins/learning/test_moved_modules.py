"""The STEP model's modules moved from ``step_plugins.learning`` to ``step_plugins.step_model`` in
0.2.0: the old paths still import, with a warning that names the new one, until 0.3.0."""

from __future__ import annotations

import importlib
import sys

import pytest

from step_framework.errors import StageApiDeprecationWarning


@pytest.mark.parametrize(("old", "new", "name"), [
    ("model", "model", "StepQwenVLForConditionalGeneration"),
    ("checkpoint", "checkpoint", "init_step_checkpoint"),
    ("tiny", "tiny", "build_tiny_step"),
    ("cli", "cli", "main"),
])
def test_an_old_module_path_warns_and_gives_the_same_object(old, new, name):
    sys.modules.pop(f"step_plugins.learning.{old}", None)
    with pytest.warns(StageApiDeprecationWarning, match=rf"step_plugins\.step_model\.{new} \(CHANGELOG"):
        moved = importlib.import_module(f"step_plugins.learning.{old}")
    assert getattr(moved, name) is getattr(importlib.import_module(f"step_plugins.step_model.{new}"), name)
