"""The oracle decomposer returns the episode's ground-truth subgoals, built through the registry."""

from __future__ import annotations

import pytest

from step_framework.errors import UserError
from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, Subgoal
from step_plugins.sapien_env.vocabulary import VOCABULARY


class _Environment:
    """Just enough environment for a factory that reads the vocabulary."""

    def vocabulary(self):
        return VOCABULARY


def test_oracle_returns_the_ground_truth_subgoals():
    spec = load_plugins().stages.get("task_decomposer", "oracle")
    oracle = spec.build(spec.params(), BuildContext(seed=0))
    subgoals = (Subgoal("navigate", "Apple"), Subgoal("pickup", "Apple"), Subgoal("put", "Apple", "Fridge"))
    episode = EpisodeSpec("e1", "pick_and_place_simple", "Put an apple in the fridge.", subgoals=subgoals)
    got = oracle.decompose(episode)
    assert got == list(subgoals)
    got.append(Subgoal("stop"))
    assert oracle.decompose(episode) == list(subgoals)  # a copy, not the episode's own tuple


def test_rules_builds_through_the_registry_from_the_environments_vocabulary():
    spec = load_plugins().stages.get("task_decomposer", "rules")
    rules = spec.build(spec.params(), BuildContext(seed=0, stages={"environment": _Environment()}))
    got = rules.decompose(EpisodeSpec("e2", "objectnav", "Find a laptop."))
    assert got == [Subgoal("navigate", "Laptop", None, got[0].text)]


def test_rules_without_an_environment_is_a_user_error():
    spec = load_plugins().stages.get("task_decomposer", "rules")
    with pytest.raises(UserError, match="vocabulary"):
        spec.build(spec.params(), BuildContext(seed=0))
