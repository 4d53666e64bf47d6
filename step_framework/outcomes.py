"""How each decision of an episode went, as a planner learns it from its inputs.

The loop tells a planner the outcome of its previous decision through ``PlannerInput.failure``
(None: it worked). :class:`DecisionOutcomes` keeps those answers so that a stage, or a data
engine that records what a planner saw, can line them up with ``PlannerInput.history``.
"""

from __future__ import annotations

from .types import FailureCode, PlannerInput


class DecisionOutcomes:
    """Outcomes of an episode's decisions, one per ``PlannerInput.history`` entry."""

    def __init__(self) -> None:
        self._codes: dict[int, FailureCode | None] = {}

    def clear(self) -> None:
        """Forget the episode (call it when a new one starts)."""
        self._codes.clear()

    def update(self, planner_input: PlannerInput) -> list[FailureCode | None]:
        """Record this call's news; the outcomes aligned with ``planner_input.history``
        (a decision whose outcome never came counts as one that worked)."""
        n = len(planner_input.history)
        if n:
            self._codes[n - 1] = planner_input.failure
        return [self._codes.get(i) for i in range(n)]
