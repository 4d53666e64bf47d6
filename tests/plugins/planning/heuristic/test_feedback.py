"""The planner branches on the failure code of the last decision, never on its wording."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from step_framework.types import FailureCode, Subgoal
from step_plugins.planning import heuristic
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams
from step_plugins.sapien_env.vocabulary import VOCABULARY


def _after_failure(make_input, subgoal, failure, message, held=None):
    """The decision after the subgoal's interaction failed with ``failure``, said as ``message``."""
    planner = HeuristicPlanner(HeuristicParams(), VOCABULARY)
    first = planner.decide(make_input({}, "Fridge", subgoal, depth_m=1.0, held=held)).decision
    again = make_input({}, "Fridge", subgoal, depth_m=1.0, held=held)
    again.history, again.failure, again.feedback = [first], failure, message
    return planner.decide(again).decision


@pytest.mark.parametrize(
    ("subgoal", "held", "failure", "messages", "expected"),
    [
        (Subgoal("put", "Apple", "Fridge"), "Apple", FailureCode.CLOSED,
         ("the Fridge is closed", "Kühlschrank zu"), "OpenObject Fridge"),
        (Subgoal("open", "Fridge"), None, FailureCode.ALREADY,
         ("the Fridge is already open", "nothing to do"), "stop"),
        (Subgoal("open", "Fridge"), None, FailureCode.NOT_VISIBLE,
         ("the Fridge is not visible", "where?"), "LookUp"),
    ],
)
def test_the_choice_does_not_depend_on_the_feedback_wording(make_input, subgoal, held, failure, messages, expected):
    got = [_after_failure(make_input, subgoal, failure, m, held) for m in messages]
    assert got[0] == got[1]
    assert got[0].describe() == expected


@pytest.mark.parametrize(
    ("subgoal", "held", "message", "retry"),
    [(Subgoal("put", "Apple", "Fridge"), "Apple", "the Fridge is closed", "PutObject Fridge"),
     (Subgoal("open", "Fridge"), None, "the Fridge is already open", "OpenObject Fridge"),
     (Subgoal("open", "Fridge"), None, "the Fridge is not visible", "OpenObject Fridge")],
)
def test_the_words_alone_change_nothing(make_input, subgoal, held, message, retry):
    """A message that names a failure, under another code, is a plain failure: it retries."""
    assert _after_failure(make_input, subgoal, FailureCode.OTHER, message, held).describe() == retry


def test_the_feedback_is_only_repeated_in_the_chain_of_thought():
    """Every read of ``.feedback`` in the package is a truthiness test or an f-string's value."""
    package = Path(inspect.getfile(heuristic)).parent
    reads = 0
    for module in package.glob("*.py"):
        tree = ast.parse(module.read_text())
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr == "feedback":
                reads += 1
                parent = parents[node]
                allowed = isinstance(parent, ast.FormattedValue) or (isinstance(parent, ast.If) and parent.test is node)
                assert allowed, f"{module.name}:{node.lineno} reads the feedback's words"
    assert reads  # the chain of thought still repeats it
