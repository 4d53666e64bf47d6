"""Registers this package's stages with the STEP framework."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import StageRegistry


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Stages of step_plugins.vlm (filled in as they land)."""
