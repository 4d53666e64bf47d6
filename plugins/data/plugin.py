"""Declares the data engine's kinds (teacher, judge, skill) and registers its components."""

from __future__ import annotations

from step_framework import hookimpl
from step_framework.kinds import KindRegistry
from step_framework.registry import NoParams, StageRegistry


@hookimpl
def step_register_kinds(kinds: KindRegistry) -> None:
    """The kinds ``step-data`` composes; their protocols live in step_plugins.data.components."""
    from .components import Judge, SkillGenerator, Teacher  # records and protocols only: no torch

    kinds.add("teacher", Teacher, summary="writes the chain of thought that leads to a keyframe's label (Stream A)")
    kinds.add("judge", Judge, summary="audits a teacher's text against the ground truth")
    kinds.add("skill", SkillGenerator, summary="turns a keyframe into primitive-skill questions and answers (Stream B)")


@hookimpl
def step_register_stages(registry: StageRegistry) -> None:
    """Components of step_plugins.data (kinds teacher, judge and skill)."""
    registry.add(
        "teacher",
        "template",
        "step_plugins.data.teachers:build_template",
        params=NoParams,
        summary="weight-free chain of thought from templates and the ground truth (the default)",
    )
    registry.add(
        "judge",
        "rules",
        "step_plugins.data.judges:build_rules",
        params=_rules_params(),
        summary="checks the text's claims (visible objects, directions, markers) against the ground truth",
    )
    from . import model_teacher, skills  # pydantic params only: neither imports torch

    model_teacher.register(registry)
    skills.register(registry)


def _rules_params() -> type:
    from .judges import RulesJudgeParams

    return RulesJudgeParams
