"""Registers this package's stages with the STEP framework."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import StageRegistry

from .params import FmmParams


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Stages of step_plugins.navigation: the FMM local planner."""
    registry.add(
        "local_planner",
        "fmm",
        "step_plugins.navigation.fmm:build",
        params=FmmParams,
        summary="Fast Marching Method on the semantic map: one MoveAhead/Rotate per call, 'unreachable' when walled off",
    )
