"""The oracle decomposer returns the episode's ground-truth subgoals, built through the registry."""

from __future__ import annotations

from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, Subgoal


def test_oracle_returns_the_ground_truth_subgoals():
    spec = load_plugins().stages.get("task_decomposer", "oracle")
    oracle = spec.build(spec.params(), BuildContext(seed=0))
    subgoals = (Subgoal("navigate", "Apple"), Subgoal("pickup", "Apple"), Subgoal("put", "Apple", "Fridge"))
    episode = EpisodeSpec("e1", "pick_and_place_simple", "Put an apple in the fridge.", subgoals=subgoals)
    got = oracle.decompose(episode)
    assert got == list(subgoals)
    got.append(Subgoal("stop"))
    assert oracle.decompose(episode) == list(subgoals)  # a copy, not the episode's own tuple


def test_rules_builds_through_the_registry_without_an_environment():
    spec = load_plugins().stages.get("task_decomposer", "rules")
    rules = spec.build(spec.params(), BuildContext(seed=0))
    got = rules.decompose(EpisodeSpec("e2", "objectnav", "Find a laptop."))
    assert got == [Subgoal("navigate", "Laptop", None, got[0].text)]
