"""What the planner assumes about categories: which open, which are carried, where things go.

Read from the SAPIEN environment's vocabulary when it is installed (the benchmark's own
affordances), else ALFRED's defaults.
"""

from __future__ import annotations

try:
    from step_plugins.sapien_env import vocabulary as _vocabulary
except ImportError:  # another environment: ALFRED's usual sets
    _vocabulary = None

OPENABLE: frozenset[str] = (
    frozenset(_vocabulary.OPENABLE) if _vocabulary else frozenset({"Fridge", "Cabinet", "Drawer", "Microwave", "Safe"})
)
#: Receptacle categories each carried object is usually found in or on, most likely first.
USUAL_PLACES: dict[str, tuple[str, ...]] = dict(_vocabulary.OBJECT_RECEPTACLES) if _vocabulary else {}
PICKUPABLE: frozenset[str] = frozenset(_vocabulary.OBJECTS) if _vocabulary else frozenset(USUAL_PLACES)


def containers_to_search(target: str) -> list[str]:
    """Openable categories that may hide ``target``, the usual ones first, then the rest."""
    usual = [c for c in USUAL_PLACES.get(target, ()) if c in OPENABLE]
    return usual + sorted(OPENABLE - set(usual))
