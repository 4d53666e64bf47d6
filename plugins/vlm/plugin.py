"""Registers the model-backed stages: two planners, a decomposer and a segmenter.

Factories are ``"module:attribute"`` strings: torch and transformers are imported only when a
recipe builds one of these stages.
"""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import StageRegistry

from .params import GroundedSAMParams, OpenAIPlannerParams, QwenVLPlannerParams, VLMDecomposerParams


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Stages of step_plugins.vlm."""
    registry.add(
        "planner",
        "qwen_vl",
        "step_plugins.vlm.planner:make_qwen_vl_planner",
        params=QwenVLPlannerParams,
        summary="Qwen2.5-VL (transformers) point-level planner: markers, map, chain of thought",
    )
    registry.add(
        "planner",
        "openai",
        "step_plugins.vlm.planner:make_openai_planner",
        params=OpenAIPlannerParams,
        summary="the qwen_vl prompts sent to an OpenAI-compatible server (vLLM, SGLang)",
    )
    registry.add(
        "task_decomposer",
        "vlm",
        "step_plugins.vlm.decomposer:make_vlm_decomposer",
        params=VLMDecomposerParams,
        summary="the planner's model breaks the instruction into primitive subgoals",
        reads=("planner",),  # backend=planner shares the planner's model: it reads the planner's params
    )
    registry.add(
        "segmenter",
        "grounded_sam",
        "step_plugins.vlm.grounded_sam:make_grounded_sam",
        params=GroundedSAMParams,
        summary="GroundingDINO boxes + SAM masks; {ground, carpet} for traversability",
    )
