"""Moves a planner can tell will fail before it takes them: a look past the camera's limit, a
step into something in view.

- :class:`PitchLimits` remembers, for the episode, the camera pitches at which a look failed
  with ``pitch_limit``: the camera's limits, learned from the planner's own failures (no
  environment's figures), so a look that failed at a pitch is not tried there again, wherever
  the agent stands (``StepLiteParams.remember_pitch_limits``).
- :func:`blocked_ahead`: the view shows something in the way nearer than a distance (the
  heuristic's clear-floor test, :func:`~step_plugins.planning.scene.clear_ahead`;
  ``StepLiteParams.move_clear_m``).
"""

from __future__ import annotations

from step_framework.types import BaseAction, FailureCode, PlannerInput
from step_plugins.planning.scene import clear_ahead

LOOKS: tuple[str, ...] = (BaseAction.LOOK_UP.value, BaseAction.LOOK_DOWN.value)


def _pitch(planner_input: PlannerInput) -> int:
    return round(planner_input.observation.camera_pitch_deg)


class PitchLimits:
    """The (look, camera pitch in degrees) pairs that failed at the camera's limit this episode."""

    def __init__(self) -> None:
        self._failed: set[tuple[str, int]] = set()

    def clear(self) -> None:
        """Forget the episode (call it when a new one starts)."""
        self._failed.clear()

    def update(self, planner_input: PlannerInput) -> None:
        """Note the previous decision when it was a look that failed at the limit (a failed look
        leaves the pitch as it was, so the pitch now is the one it failed at)."""
        history = planner_input.history
        if planner_input.failure != FailureCode.PITCH_LIMIT or not history:
            return
        last = history[-1]
        if last.kind == "base_action" and last.action in LOOKS:
            self._failed.add((str(last.action), _pitch(planner_input)))

    def ruled_out(self, planner_input: PlannerInput) -> list[str]:
        """The looks that failed before at the camera's present pitch."""
        pitch = _pitch(planner_input)
        return [look for look in LOOKS if (look, pitch) in self._failed]


def blocked_ahead(planner_input: PlannerInput, clear_m: float) -> bool:
    """Whether the view shows something in the way nearer than ``clear_m`` (without a depth
    image nothing is)."""
    depth = planner_input.observation.depth
    return depth is not None and depth.size > 0 and clear_ahead(planner_input) < clear_m
