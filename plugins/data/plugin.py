"""Registers the data engine's components: teachers, judges and skill generators."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.registry import StageRegistry


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Components of step_plugins.data (kinds teacher, judge and skill)."""
