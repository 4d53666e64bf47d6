"""step-train finds the recipe's trainer in the registry (kind ``trainer``), not by importing it."""

from __future__ import annotations

import io
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from step_framework import plugins as plugin_loading
from step_framework.training import TrainOutcome, TrainRequest
from step_plugins.learning import train_cli

SEEN: list[TrainRequest] = []


class EchoRecipe(BaseModel):
    """A recipe of the test's trainer."""

    model_config = ConfigDict(extra="forbid")
    trainer: str = Field(description="echo")
    name: str = Field(description="experiment name")
    seed: int = Field(0, description="seed")
    plugins: list[str] = Field(default_factory=list, description="modules")
    stop: bool = Field(False, description="end as a preempted run would")


class EchoTrainer:
    """Records the request and says where it would have trained."""

    def __init__(self, recipe: EchoRecipe, context) -> None:
        self.recipe = recipe

    def train(self, request: TrainRequest) -> TrainOutcome:
        SEEN.append(request)
        return TrainOutcome(Path("runs/echo"), (f"echo {self.recipe.name}",), interrupted=self.recipe.stop)


def _with_echo(monkeypatch) -> None:
    real = plugin_loading.load_plugins

    def load_plugins(modules=(), autoload=None):
        loaded = real(modules, autoload)
        if "echo" not in loaded.stages.names("trainer"):
            loaded.stages.current_plugin = "test"
            loaded.stages.add("trainer", "echo", EchoTrainer, params=EchoRecipe, summary="echoes")
        return loaded

    monkeypatch.setattr(plugin_loading, "load_plugins", load_plugins)


def _step_train(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = train_cli.main(list(argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


def test_the_recipes_trainer_is_built_from_the_registry_and_given_the_request(monkeypatch, tmp_path):
    _with_echo(monkeypatch)
    recipe = tmp_path / "echo.yaml"
    recipe.write_text("trainer: echo\nname: first\n")
    SEEN.clear()
    code, out, err = _step_train(str(recipe), "name=second", "--overwrite", "-q")
    assert code == 0, err
    assert out == "echo second\n"
    [request] = SEEN
    assert request.overwrite and not request.resume and not request.show_progress
    assert request.loaded.recipe.name == "second" and request.argv[0] == "step-train"


def test_an_interrupted_run_exits_130_with_its_summary_on_stderr(monkeypatch, tmp_path):
    _with_echo(monkeypatch)
    recipe = tmp_path / "echo.yaml"
    recipe.write_text("trainer: echo\nname: x\nstop: true\n")
    code, out, err = _step_train(str(recipe), "-q")
    assert (code, out, err) == (130, "", "echo x\n")


def test_an_unknown_trainer_exits_2_naming_the_installed_ones(tmp_path):
    recipe = tmp_path / "bad.yaml"
    recipe.write_text("trainer: step_lyte\nname: x\n")
    code, _, err = _step_train(str(recipe))
    assert code == 2 and "Traceback" not in err
    assert "unknown trainer 'step_lyte'" in err and "step_lite" in err and "vlm" in err


def test_the_trainer_may_come_from_a_parent_recipe_or_an_override(monkeypatch, tmp_path):
    _with_echo(monkeypatch)
    (tmp_path / "parent.yaml").write_text("trainer: echo\nname: parent\n")
    (tmp_path / "child.yaml").write_text("extends: parent.yaml\nname: child\n")
    (tmp_path / "plain.yaml").write_text("name: plain\n")
    assert _step_train(str(tmp_path / "child.yaml"), "--overwrite", "-q")[:2] == (0, "echo child\n")
    assert _step_train(str(tmp_path / "plain.yaml"), "trainer=echo", "--overwrite", "-q")[:2] == (0, "echo plain\n")
