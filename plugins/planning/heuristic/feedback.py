"""What the environment's feedback on the last decision says, in one place.

The planner reads the words of the message; these predicates are the only code that does,
so switching to machine-readable failure codes changes this module alone.
"""

from __future__ import annotations

from step_framework.types import PlannerInput


def said_already(inp: PlannerInput) -> bool:
    """The interaction's effect already held (e.g. "already open")."""
    return "already" in inp.feedback


def said_no_room(inp: PlannerInput) -> bool:
    """The receptacle has no room for the object."""
    return "no room" in inp.feedback


def said_closed(inp: PlannerInput) -> bool:
    """The receptacle is closed."""
    return "is closed" in inp.feedback


def said_not_visible(inp: PlannerInput) -> bool:
    """The interaction's target was not visible."""
    return "not visible" in inp.feedback
