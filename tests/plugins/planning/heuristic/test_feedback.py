"""The only place that reads the words of the environment's feedback."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from step_framework.types import Subgoal
from step_plugins.planning import heuristic
from step_plugins.planning.heuristic import feedback


@pytest.mark.parametrize(
    ("said", "message"),
    [(feedback.said_already, "the Fridge is already open"), (feedback.said_no_room, "no room for the Apple"),
     (feedback.said_closed, "the Fridge is closed"), (feedback.said_not_visible, "the Apple is not visible")],
)
def test_each_predicate_recognises_its_message_and_no_other(said, message, make_input):
    inp = make_input({}, None, Subgoal("navigate", "Fridge"))
    inp.feedback = message
    assert said(inp)
    inp.feedback = "blocked"
    assert not said(inp)


def test_no_other_module_reads_the_feedback_words():
    package = Path(inspect.getfile(heuristic)).parent
    for module in package.glob("*.py"):
        if module.name == "feedback.py":
            continue
        assert "in inp.feedback" not in module.read_text(), f"{module.name} reads the feedback's words"
