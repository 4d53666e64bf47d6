"""Test plugin: registers a stage of the ``scorer`` kind that kind_plugin.py declares."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.stages import StageBase


class StepCounter(StageBase):
    """Scores an episode by its step count."""

    def __init__(self, params, context) -> None:
        pass

    def score(self, result) -> float:
        return float(result.steps)


@hookimpl
def step_register_stages(registry):
    registry.add("scorer", "steps", StepCounter, summary="the episode's step count")
