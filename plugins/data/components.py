"""The swappable parts of the data engine: teachers, judges and skill generators.

Each is registered like a stage (``registry.add("teacher", name, factory, params=...)``) and
built as ``factory(params, context)`` with a :class:`~step_framework.stages.BuildContext`.

* a **teacher** writes the chain of thought that leads to a keyframe's label;
* a **judge** audits a teacher's text against the ground truth (the second stage of eq. 10;
  the first, consistency, is the planner's own parser and is not swappable);
* a **skill** generator turns a keyframe into primitive-skill questions (Stream B).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from step_framework.types import Decision

from .keyframe import Keyframe


@dataclass(frozen=True)
class TeacherText:
    """A teacher's answer: the whole assistant turn (reasoning, then ``Decision: ...``)."""

    text: str
    tokens_in: int = 0
    tokens_out: int = 0


@dataclass(frozen=True)
class Verdict:
    """A judge's audit: ``reason`` is a short code (``wrong_visible``, ``wrong_direction``, ...)
    when the text is rejected, None when it passes."""

    reason: str | None = None
    detail: str = ""

    @property
    def passed(self) -> bool:
        return self.reason is None


PASS = Verdict()


@dataclass(frozen=True)
class SkillSample:
    """One Stream B question with its checkable answer.

    Attributes:
        skill: the generator's type name (``pose``, ``direction``, ...).
        question: the user text (without image tags).
        answer: the assistant text.
        images: which keyframe images the question shows, in order: ``"view"``, ``"map"``,
            ``"north_map"``; empty for text-only questions (task breakdown).
        truth: the ground-truth values the answer was made from (for tests and audits).
    """

    skill: str
    question: str
    answer: str
    images: tuple[str, ...] = ()
    truth: dict[str, Any] = field(default_factory=dict)


class Teacher(Protocol):
    """Writes the reasoning for a labelled keyframe."""

    def write(self, keyframe: Keyframe, label: Decision, prompt: Any) -> TeacherText:
        """The assistant turn for ``keyframe`` ending in ``label``; ``prompt`` is the planner
        prompt (:class:`~step_plugins.vlm.prompts.Prompt`) the sample will train on."""


class Judge(Protocol):
    """Audits a teacher's text."""

    def judge(self, keyframe: Keyframe, label: Decision, text: str, prompt: Any = None) -> Verdict:
        """Pass or reject ``text``; ``prompt`` is the planner prompt the sample trains on."""


class SkillGenerator(Protocol):
    """Makes primitive-skill questions from a keyframe (any number, often zero or one)."""

    #: keyframe images the generator needs saved (``"north_map"`` asks for a north-up render)
    needs: frozenset[str]

    def generate(self, keyframe: Keyframe) -> list[SkillSample]: ...
