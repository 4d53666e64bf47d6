"""Which containers near the agent it opened or closed: what its own interactions showed.

The network cannot see whether a container is open, so it may open one it opened a moment ago
(the environment answers ``already``) and again from the next spot. :class:`Openings` keeps,
per episode, the state each opening or closing left a container in, as the planner's history
and the loop's answers tell it: a success, or ``already`` (it was in that state). A container
is a category and the place the agent stood when it acted (within ``NEAR_M``), since one
category may have several instances.
"""

from __future__ import annotations

import math

from step_framework.types import FailureCode, Interaction, PlannerInput

#: How near the agent must stand to where it acted on a container for it to count as that one (m).
NEAR_M: float = 1.5
_OPENING = {Interaction.OPEN.value: True, Interaction.CLOSE.value: False}


class Openings:
    """The open or closed state of the containers the agent acted on in this episode."""

    def __init__(self) -> None:
        self._known: list[tuple[str, float, float, bool]] = []  # (category, x, y, open)
        self._pending: tuple[str, float, float, bool] | None = None  # the last call's opening or closing

    def clear(self) -> None:
        """Forget the episode (call it when a new one starts)."""
        self._known.clear()
        self._pending = None

    def update(self, planner_input: PlannerInput) -> None:
        """Learn how the previous call's opening or closing went (call once per decision)."""
        pending, self._pending = self._pending, None
        if pending is None or not planner_input.history:
            return
        if planner_input.failure is None or planner_input.failure == FailureCode.ALREADY:
            category, x, y, opened = pending
            self._known = [k for k in self._known if not (k[0] == category and math.dist(k[1:3], (x, y)) < NEAR_M)]
            self._known.append(pending)

    def acting(self, planner_input: PlannerInput, action: str | None, category: str | None) -> None:
        """Note the decision this call takes (only an opening or closing matters)."""
        if action in _OPENING and category:
            pose = planner_input.observation.pose
            self._pending = (category, pose.x, pose.y, _OPENING[action])

    def states_near(self, planner_input: PlannerInput) -> dict[str, bool]:
        """Per category acted on near the agent's spot: whether its nearest container there is open."""
        pose = planner_input.observation.pose
        nearest: dict[str, tuple[float, bool]] = {}
        for name, x, y, opened in self._known:
            distance = math.dist((x, y), (pose.x, pose.y))
            if distance < NEAR_M and (name not in nearest or distance < nearest[name][0]):
                nearest[name] = (distance, opened)
        return {name: opened for name, (_, opened) in nearest.items()}
