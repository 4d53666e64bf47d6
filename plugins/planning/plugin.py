"""Registers this package's stages with the STEP framework."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import NoParams, StageRegistry

from .params import HeuristicParams, RulesParams, WordNetParams


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Stages of step_plugins.planning: three task decomposers and the heuristic planner."""
    registry.add(
        "task_decomposer",
        "oracle",
        "step_plugins.planning.decomposers:build_oracle",
        params=NoParams,
        summary="the episode's ground-truth subgoals (the paper's Oracle Goal)",
        privileged=True,
        oracle="goal",
    )
    registry.add(
        "task_decomposer",
        "rules",
        "step_plugins.planning.decomposers:build_rules",
        params=RulesParams,
        summary="parses templated and paraphrased instructions into primitive subgoals (no model)",
    )
    registry.add(
        "task_decomposer",
        "wordnet",
        "step_plugins.planning.wordnet_decomposer:build_wordnet",
        params=WordNetParams,
        summary="the rules parser after words it does not know are mapped onto known ones through WordNet",
    )
    registry.add(
        "planner",
        "heuristic",
        "step_plugins.planning.heuristic:build",
        params=HeuristicParams,
        summary="weight-free spatial reasoner: explicit chain of thought, markers/map/frontiers, the embedded default",
    )
