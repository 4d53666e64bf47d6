"""Every command that runs a recipe takes the same recipe arguments, from one helper."""

from __future__ import annotations

import pytest

from step_framework.cli import _parser as run_parser
from step_framework.errors import UserError
from step_plugins.data.cli import _run_parser as data_parser
from step_plugins.learning.train_cli import _parser as train_parser

PARSERS = {"step-run": run_parser, "step-data": data_parser, "step-train": train_parser}


@pytest.mark.parametrize("command", PARSERS)
def test_the_recipe_arguments_are_the_same_everywhere(command):
    args = PARSERS[command]().parse_intermixed_args(["r.yaml", "run.seed=4", "--print-recipe", "-q", "--overwrite"])
    assert (args.recipe, args.overrides, args.print_recipe, args.quiet, args.resume, args.overwrite) == (
        "r.yaml", ["run.seed=4"], True, True, False, True)
    with pytest.raises(UserError, match="not allowed with argument"):
        PARSERS[command]().parse_intermixed_args(["r.yaml", "--resume", "--overwrite"])


@pytest.mark.parametrize("command", ["step-run", "step-data"])
def test_commands_that_run_episodes_also_take_the_episode_arguments(command):
    args = PARSERS[command]().parse_intermixed_args(["r.yaml", "--fail-fast", "--backend", "ray", "-p", "m", "-p", "n"])
    assert (args.fail_fast, args.backend, args.address, args.plugins) == (True, "ray", None, ["m", "n"])


def test_step_train_runs_no_episodes_and_refuses_their_arguments():
    with pytest.raises(UserError, match="unrecognized arguments: --fail-fast"):
        train_parser().parse_intermixed_args(["r.yaml", "--fail-fast"])
