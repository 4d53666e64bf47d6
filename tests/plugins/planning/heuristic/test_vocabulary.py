"""The household facts the planner reads are the vocabulary it was given, and nothing else."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

from step_framework.types import FailureCode, Subgoal
from step_plugins.planning import heuristic
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.params import HeuristicParams
from step_plugins.sapien_env.vocabulary import VOCABULARY


def test_the_planner_reads_the_vocabulary_it_was_given(make_input):
    counts_fridge_as_structure = dataclasses.replace(VOCABULARY, structural=VOCABULARY.structural | {"Fridge"})
    inp = make_input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    assert "I see Fridge." in HeuristicPlanner(HeuristicParams(), VOCABULARY).decide(inp).reasoning
    reply = HeuristicPlanner(HeuristicParams(), counts_fridge_as_structure).decide(inp)
    assert "I see no objects" in reply.reasoning


def test_the_planner_opens_only_what_its_vocabulary_says_opens(make_input):
    """A put into a closed receptacle opens it first, unless the vocabulary says it does not open."""
    def after_closed(vocabulary):
        planner = HeuristicPlanner(HeuristicParams(), vocabulary)
        subgoal = Subgoal("put", "Apple", "Fridge")
        put = planner.decide(make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple")).decision
        retry = make_input({}, "Fridge", subgoal, depth_m=1.0, held="Apple")
        retry.history, retry.failure = [put], FailureCode.CLOSED
        return planner.decide(retry).decision.describe()

    fridge_does_not_open = dataclasses.replace(VOCABULARY, openable=VOCABULARY.openable - {"Fridge"})
    assert after_closed(VOCABULARY) == "OpenObject Fridge"
    assert after_closed(fridge_does_not_open) == "PutObject Fridge"


def test_no_module_of_the_package_imports_the_benchmark_or_keeps_category_tables():
    package = Path(inspect.getfile(heuristic)).parent
    # the package, and the planning modules it builds on (the scene used to keep STRUCTURE)
    modules = sorted(package.glob("*.py")) + [package.parent / "scene.py", package.parent / "params.py"]
    assert all(m.exists() for m in modules)
    # category names a table of facts would have to spell out (the sapien vocabulary's own words)
    names = ("Floor", "Carpet", "Wall", "Fridge", "Cabinet", "Drawer", "Microwave", "CounterTop")
    for module in modules:
        text = module.read_text()
        assert "sapien_env" not in text and "affordances" not in text and "STRUCTURE" not in text, module.name
        for name in names:
            assert f'"{name}"' not in text and f"'{name}'" not in text, f"{module.name} names {name}"
