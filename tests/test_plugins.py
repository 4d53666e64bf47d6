"""Plugin loading: start-up failures for misspelt hooks, duplicates, unknown kinds and imports."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from step_framework import __version__
from step_framework.cli import main
from step_framework.errors import UserError
from step_framework.plugins import load_plugins

BAD = Path(__file__).parent / "bad_plugins"
TOY = Path(__file__).parent / "toy" / "toy_plugin.py"
KIND = Path(__file__).parent / "toy" / "kind_plugin.py"
SCORER = Path(__file__).parent / "toy" / "scorer_plugin.py"


def test_misspelt_hook_fails_at_start_naming_the_plugin_and_hook():
    with pytest.raises(UserError) as info:
        load_plugins([str(BAD / "misspelt_hook.py")], autoload=False)
    assert "step_register_stage" in info.value.message and "misspelt_hook" in info.value.message


def test_duplicate_stage_names_both_plugins():
    with pytest.raises(UserError) as info:
        load_plugins([str(TOY), str(BAD / "duplicate_stage.py")], autoload=False)
    message = info.value.message
    assert "planner 'toy_greedy' is registered twice" in message
    assert "toy_plugin" in message and "duplicate_stage" in message


def test_unknown_stage_kind():
    with pytest.raises(UserError) as info:
        load_plugins([str(BAD / "unknown_kind.py")], autoload=False)
    assert "registers detector 'yolo': unknown kind 'detector' (no installed plugin declares it)" in info.value.message
    assert "planner" in info.value.hint and "step_register_kinds" in info.value.hint


def test_a_kind_a_plugin_declares_takes_stages_from_any_plugin_loaded_in_any_order():
    plugins = load_plugins([str(SCORER), str(KIND)], autoload=False)  # the stage's plugin loads first
    spec = plugins.stages.get("scorer", "steps")
    assert spec.plugin == str(SCORER) and plugins.stages.kinds.get("scorer").plugin == str(KIND)
    assert plugins.stages.kinds.methods("scorer") == ["score"]
    assert spec.build(spec.params(), None).score(type("Result", (), {"steps": 7})) == 7.0
    assert [s.kind for s in plugins.stages][-1] == "scorer"  # declared kinds list after the loop's


def test_a_stage_of_a_kind_its_declaring_plugin_did_not_load_is_refused():
    with pytest.raises(UserError) as info:
        load_plugins([str(SCORER)], autoload=False)
    assert "registers scorer 'steps': unknown kind 'scorer'" in info.value.message
    assert "step_register_kinds" in info.value.hint


def test_a_kind_declared_twice_names_both_plugins():
    with pytest.raises(UserError) as info:
        load_plugins([str(KIND), str(BAD / "redeclared_kind.py")], autoload=False)
    message = info.value.message
    assert "declares kind 'scorer'" in message and "redeclared_kind" in message and "kind_plugin" in message


def test_step_run_plugins_lists_a_declared_kind_with_its_plugin(capsys):
    assert main(["plugins", "-p", str(KIND), "-p", str(SCORER)]) == 0
    out = capsys.readouterr().out
    assert f"  scorer: steps  [declared by {KIND}: scores a finished episode]" in out
    assert f"      scorer steps" in out and "  planner: " in out


def test_import_failure_names_the_plugin(capsys, toy_recipe):
    code = main([str(toy_recipe()), "-p", str(BAD / "broken_import.py"), "--print-recipe"])
    err = capsys.readouterr().err
    assert code == 2 and "broken_import.py" in err and "a_module_that_does_not_exist" in err
    assert "Traceback" not in err


def test_step_run_plugins_lists_plugins_versions_and_stages(capsys):
    assert main(["plugins", "-p", str(TOY)]) == 0
    out = capsys.readouterr().out
    assert f"step-framework {__version__}" in out
    assert "environment toy_grid" in out and "planner toy_greedy" in out
    assert "local" in out  # a plugin loaded by path has no distribution


def test_registration_imports_nothing_heavy():
    code = (
        "import sys; from step_framework.plugins import load_plugins; p = load_plugins(); "
        "heavy = [m for m in ('torch', 'transformers', 'sapien', 'cv2', 'skfmm') if m in sys.modules]; "
        "print(len(p.stages), heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    count, heavy = out.split(" ", 1)
    assert heavy.strip() == "[]", out
    assert int(count) >= 1


def test_autoload_can_be_disabled(monkeypatch):
    monkeypatch.setenv("STEP_DISABLE_PLUGIN_AUTOLOAD", "1")
    plugins = load_plugins([str(TOY)])
    assert {spec.plugin for spec in plugins.stages} == {str(TOY)}


def test_step_register_stages_attributes_each_stage_to_its_plugin():
    plugins = load_plugins([str(TOY)], autoload=False)
    impls = [impl.plugin_name for impl in plugins.hook.step_register_stages.get_hookimpls()]
    assert str(TOY) in impls
    spec = plugins.stages.get("environment", "toy_grid")
    assert spec.plugin == str(TOY) and spec.summary == "test grid world"
