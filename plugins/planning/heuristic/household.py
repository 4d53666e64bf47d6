"""The household facts the planner reads, gathered once: which categories open, which can be
carried, where carried things usually are, which categories are structure."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Household:
    """Facts about categories; the planner's pieces read them here, never from the modules."""

    openable: frozenset[str]  # categories that open and close (containers)
    pickupable: frozenset[str]  # categories the agent can carry
    usual_places: Mapping[str, tuple[str, ...]]  # carried category -> receptacles, most likely first
    structure: frozenset[str]  # floor, walls and the like: never a target, never "seen"
    containers_to_search: Callable[[str], list[str]]  # openables that may hide a category, usual first

    @classmethod
    def current(cls) -> Household:
        """The facts of the installed environment (``affordances``) and the scene's structure."""
        from .. import affordances, scene

        return cls(
            openable=affordances.OPENABLE,
            pickupable=affordances.PICKUPABLE,
            usual_places=affordances.USUAL_PLACES,
            structure=scene.STRUCTURE,
            containers_to_search=affordances.containers_to_search,
        )
