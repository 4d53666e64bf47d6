"""What the agent put down, so that fetching another one does not take it back (``fetch_another``).

A task such as "put two candles on the counter" breaks down into fetching a candle twice. The
network's interaction names a category and the loop takes whichever instance of it the view shows,
so the second fetch picks up the candle the agent has just put down, and every subgoal ends done
with one candle in place. :class:`Placed` keeps, per episode, where the agent's own puts left an
object of each category: the nearest instance of the category in view after a put that went fine.
While a subgoal fetches another object of such a category (a ``navigate`` to it, or its
``pickup`` right after a ``navigate`` to it, as the heuristic planner tells them apart) the
planner neither stops at nor picks up one within ``AVOID_RADIUS_M`` of those places, and aims its
pickup at another instance in view.
"""

from __future__ import annotations

from step_framework.types import Interaction, PlannerInput
from step_plugins.planning.scene import Sighting, sight

#: An instance this near to where the agent put one down counts as that one (m).
AVOID_RADIUS_M: float = 0.5


def fetched_category(planner_input: PlannerInput) -> str | None:
    """The category the current subgoal fetches another object of: a ``navigate`` to it, or a
    ``pickup`` of it right after a ``navigate`` to it; else None."""
    subgoal, index = planner_input.subgoal, planner_input.subgoal_index
    if subgoal is None or not subgoal.target:
        return None
    if subgoal.action == "navigate":
        return subgoal.target
    before = planner_input.subgoals[index - 1] if 0 < index <= len(planner_input.subgoals) else None
    if subgoal.action == "pickup" and before is not None and before.action == "navigate" and before.target == subgoal.target:
        return subgoal.target
    return None


class Placed:
    """Where the agent's own puts left an object, per category, in this episode."""

    def __init__(self) -> None:
        self._places: dict[str, list[tuple[float, float]]] = {}
        self._pending: str | None = None  # the category the last call put down

    def clear(self) -> None:
        """Forget the episode (call it when a new one starts)."""
        self._places.clear()
        self._pending = None

    def places(self, category: str) -> list[tuple[float, float]]:
        return list(self._places.get(category, ()))

    def update(self, planner_input: PlannerInput) -> None:
        """Learn where the previous call's put left its object (call once per decision)."""
        category, self._pending = self._pending, None
        if category is None or planner_input.failure is not None or planner_input.segmentation is None:
            return
        seen = sight(planner_input.observation, planner_input.segmentation, category)
        if seen is not None and seen.world is not None:
            self._places.setdefault(category, []).append(seen.world)

    def acting(self, planner_input: PlannerInput, action: str | None) -> None:
        """Note the decision this call takes (only a put matters: what the agent holds goes down)."""
        held = planner_input.observation.held_object
        self._pending = held if action == Interaction.PUT.value and held else None

    def other(self, planner_input: PlannerInput, category: str) -> Sighting | None:
        """The nearest instance of ``category`` in view that the agent did not put down (None: none)."""
        if planner_input.segmentation is None:
            return None
        return sight(planner_input.observation, planner_input.segmentation, category,
                     avoid=self.places(category), avoid_radius_m=AVOID_RADIUS_M)
