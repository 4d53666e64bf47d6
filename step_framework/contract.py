"""The stage API's boundary: what a stage returns is checked against its kind's protocol.

The loop passes every value a stage returns through :class:`StageChecks`. A value of the wrong
type stops the run with a :class:`StageContractError` (a user error naming the stage, the type
returned, the type expected and the CHANGELOG entry), instead of a traceback in every episode.
A form of the previous API that still works for one minor version (a
:class:`~step_framework.types.Decision` returned from ``decide``) is adapted here, with a
:class:`~step_framework.errors.StageApiDeprecationWarning` once per stage.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
import warnings
from collections.abc import Mapping
from typing import Any, TypeVar

from . import stages as _stages
from .errors import StageApiDeprecationWarning, UserError
from .types import Decision, PlannerReply

T = TypeVar("T")

#: Where plugin authors read what changed: named in every contract error and deprecation.
CHANGELOG_ENTRY = "CHANGELOG.md, 0.2.0"


class StageContractError(UserError):
    """A stage returned a value its protocol does not allow: the run stops, it is not an episode error."""


@functools.cache
def expected_return(kind: str, method: str) -> Any:
    """The return annotation of ``method`` in ``kind``'s protocol (e.g. ``list[Subgoal]``)."""
    protocol = _stages.STAGE_PROTOCOLS[kind]
    return typing.get_type_hints(getattr(protocol, method), vars(_stages))["return"]


def _type_name(value: Any) -> str:
    cls = type(value)
    return cls.__qualname__ if cls.__module__ == "builtins" else f"{cls.__module__}.{cls.__qualname__}"


def _expected_name(expected: Any) -> str:
    return expected.__name__ if isinstance(expected, type) else str(expected).replace("step_framework.types.", "")


def _mismatch(value: Any, expected: Any) -> str | None:
    """What is wrong with ``value`` as an ``expected`` (None if nothing); lists are checked item by item."""
    if isinstance(expected, type):
        return None if isinstance(value, expected) else _type_name(value)
    if typing.get_origin(expected) is list:
        if not isinstance(value, (list, tuple)):
            return _type_name(value)
        (item,) = typing.get_args(expected)
        wrong = next((i for i, v in enumerate(value) if not isinstance(v, item)), None)
        return None if wrong is None else f"{_type_name(value)} holding a {_type_name(value[wrong])} at index {wrong}"
    raise TypeError(f"no check for return annotation {expected!r}")  # a protocol the checks do not know


class StageChecks:
    """Checks the values the stages of one run return; knows each kind's registered name."""

    def __init__(self, names: Mapping[str, str | None] | None = None) -> None:
        self.names = dict(names or {})
        self._warned: set[str] = set()

    def label(self, kind: str, stage: Any) -> str:
        """``planner 'turn' (TurnPlanner)``: the kind, the name the recipe gives it, its class."""
        name = self.names.get(kind)
        return f"{kind} {f'{name!r} ' if name else ''}({type(stage).__name__})"

    def returned(self, kind: str, stage: Any, method: str, value: T) -> T:
        """``value`` as ``stage.method()`` returned it; a wrong type raises :class:`StageContractError`."""
        expected = expected_return(kind, method)
        wrong = _mismatch(value, expected)
        if wrong is not None:
            protocol = _stages.STAGE_PROTOCOLS[kind].__name__
            raise StageContractError(
                f"{self.label(kind, stage)}.{method}() returned {wrong}; the {kind} protocol expects "
                f"{_expected_name(expected)}",
                hint=f"return a {_expected_name(expected)} (see {protocol}.{method} in step_framework/stages.py and "
                f"{CHANGELOG_ENTRY}: 'Stage return values are checked')",
            )
        return value

    def call(self, kind: str, stage: Any, method: str, *args: Any, **kwargs: Any) -> Any:
        """``stage.method(*args, **kwargs)``, its value checked by :meth:`returned`."""
        return self.returned(kind, stage, method, getattr(stage, method)(*args, **kwargs))

    def reply(self, planner: Any, answer: Any) -> PlannerReply:
        """The planner's answer as a :class:`PlannerReply`; a bare :class:`Decision` (the 0.1.0 form) is
        wrapped, with its ``reasoning=``, and warned about once per stage."""
        if isinstance(answer, Decision):
            label = self.label("planner", planner)
            if label not in self._warned:
                self._warned.add(label)
                warnings.warn(
                    f"{label}.decide() returned a Decision: return PlannerReply(decision, reasoning=...) instead "
                    f"(step_framework.types.PlannerReply); a bare Decision is refused from 0.3.0 ({CHANGELOG_ENTRY})",
                    StageApiDeprecationWarning,
                    stacklevel=2,
                )
            return PlannerReply(answer, reasoning=answer.deprecated_reasoning)
        reply = self.returned("planner", planner, "decide", answer)
        if not reply.reasoning and reply.decision.deprecated_reasoning:
            return dataclasses.replace(reply, reasoning=reply.decision.deprecated_reasoning)
        return reply
