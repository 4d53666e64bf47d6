"""The household facts the planner reads come from one object, built from the affordances."""

from __future__ import annotations

import inspect
from pathlib import Path

from step_framework.types import Subgoal
from step_plugins.planning import affordances, heuristic, scene
from step_plugins.planning.heuristic import HeuristicPlanner
from step_plugins.planning.heuristic.household import Household
from step_plugins.planning.params import HeuristicParams


def test_the_current_household_is_the_affordances_and_the_scene_structure():
    household = Household.current()
    assert household.openable == affordances.OPENABLE and household.pickupable == affordances.PICKUPABLE
    assert household.usual_places == affordances.USUAL_PLACES and household.structure == scene.STRUCTURE
    assert household.containers_to_search("Apple") == affordances.containers_to_search("Apple")


def test_the_planner_reads_the_household_it_was_given(make_input):
    household = Household.current()
    counts_fridge_as_structure = Household(
        household.openable, household.pickupable, household.usual_places,
        household.structure | {"Fridge"}, household.containers_to_search,
    )
    inp = make_input({}, "Fridge", Subgoal("navigate", "Fridge"), depth_m=3.0)
    assert "I see Fridge." in HeuristicPlanner(HeuristicParams()).decide(inp).reasoning
    decision = HeuristicPlanner(HeuristicParams(), counts_fridge_as_structure).decide(inp)
    assert "I see no objects" in decision.reasoning


def test_only_the_household_module_imports_the_facts():
    package = Path(inspect.getfile(heuristic)).parent
    for module in package.glob("*.py"):
        text = module.read_text()
        if module.name != "household.py":
            assert "affordances" not in text and "STRUCTURE" not in text, module.name
