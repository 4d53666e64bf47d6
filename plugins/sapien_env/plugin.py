"""Registers this package's stages with the STEP framework."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import NoParams, StageRegistry


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """The SAPIEN household environment and its privileged expert planner."""
    from .params import SapienEnvParams

    registry.add(
        "environment",
        "sapien",
        "step_plugins.sapien_env.environment:build",
        params=SapienEnvParams,
        summary="procedural SAPIEN apartments: ALFRED's 7 task types and ObjectNav, RGB-D + GT instances",
    )
    registry.add(
        "planner",
        "expert",
        "step_plugins.sapien_env.expert_planner:build",
        params=NoParams,
        summary="privileged shortest-path expert of the sapien environment (oracle, L*)",
        privileged=True,
        oracle="expert",
    )
