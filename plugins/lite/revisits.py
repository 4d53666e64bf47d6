"""The decisions a planner took from each state it stood in during the current subgoal.

An argmax policy is a function of what it sees: back in a state it stood in before, it takes
the same decision again, and a pair of states it moves between (turn left, turn right; walk to
a marker and back) holds it until the episode's step limit. :class:`Revisits` remembers, for
the current subgoal, which decisions were taken from each state, so that a planner can rule
them out when it stands there again (``StepLiteParams.avoid_repeats``).

A state is where the agent stands and looks and what it holds (:func:`state_of`): the floor
pose to the centimetre, the heading and the camera pitch to the degree, the held object, for
the subgoal at hand. The world's own state (a container opened since) is not in it, so an
opening and a closing at one spot count as two decisions of one state.
"""

from __future__ import annotations

from step_framework.types import Decision, PlannerInput

State = tuple[float, float, int, int, str | None]


def state_of(planner_input: PlannerInput) -> State:
    """Where ``planner_input``'s agent stands and looks, and what it holds."""
    observation = planner_input.observation
    pose = observation.pose
    return (round(pose.x, 2), round(pose.y, 2), round(pose.heading_deg) % 360,
            round(observation.camera_pitch_deg), observation.held_object)


class Revisits:
    """The decisions taken from each state during one subgoal (a new subgoal starts afresh)."""

    def __init__(self) -> None:
        self._subgoal: tuple[int, object] | None = None
        self._taken: dict[State, set[Decision]] = {}

    def clear(self) -> None:
        """Forget the episode (call it when a new one starts)."""
        self._subgoal = None
        self._taken.clear()

    def taken_here(self, planner_input: PlannerInput) -> set[Decision]:
        """The decisions taken before from ``planner_input``'s state in its subgoal (a live set:
        :meth:`record` adds to it, and a caller may empty it)."""
        subgoal = (planner_input.subgoal_index, planner_input.subgoal)
        if subgoal != self._subgoal:
            self._subgoal = subgoal
            self._taken.clear()
        return self._taken.setdefault(state_of(planner_input), set())

    def record(self, planner_input: PlannerInput, decision: Decision) -> None:
        """Note that ``decision`` was taken from ``planner_input``'s state."""
        self.taken_here(planner_input).add(decision)
