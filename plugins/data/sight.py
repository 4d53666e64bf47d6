"""What the view shows of the subgoal's objects, measured by depth (``meta.sight``).

STEP-lite reads the view as pixels, without depth, so it cannot tell an object in reach from
one a step too far, nor a clear floor from a chair ahead: the tests the heuristic makes before it
acts (:func:`~step_plugins.planning.scene.sight`, :func:`~step_plugins.planning.scene.clear_ahead`).
:func:`sight_at` makes the same measurements from a :class:`~step_framework.types.PlannerInput`
alone (its observation's depth and its segmentation): the data engine stores them with each
Stream A sample, and the planner computes them again at each decision, so training and
inference read the same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from step_framework.types import PlannerInput
from step_plugins.planning.params import HeuristicParams
from step_plugins.planning.scene import clear_ahead, sight

#: Pixels a category needs to count as seen, and how near (m, camera to surface) an object is in
#: reach: the heuristic planner's defaults, one home.
MIN_PIXELS: int = HeuristicParams.model_fields["min_target_pixels"].default
REACH_M: float = HeuristicParams.model_fields["reach_m"].default


@dataclass(frozen=True)
class ObjectSight:
    """The nearest instance of one category in view."""

    pixels: int
    range_m: float | None  # near percentile of the camera-to-surface distance (None: no depth)
    distance_m: float | None  # horizontal distance from the agent to its nearest visible part
    bearing_deg: float  # relative to the heading, positive to the left
    u: float  # its middle pixel, as a fraction of the view's width
    v: float  # and of its height


@dataclass(frozen=True)
class Sight:
    """:class:`ObjectSight` per category of the subgoal that is in view, and the free floor ahead."""

    objects: Mapping[str, ObjectSight] = field(default_factory=dict)
    clear_ahead_m: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``meta.sight``); :meth:`from_dict` restores it."""
        return {"objects": {name: asdict(seen) for name, seen in sorted(self.objects.items())},
                "clear_ahead_m": self.clear_ahead_m}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Sight:
        return cls({str(k): ObjectSight(**v) for k, v in (data.get("objects") or {}).items()},
                   float(data.get("clear_ahead_m", 0.0)))


def _finite(value: float, digits: int = 3) -> float | None:
    return round(value, digits) if math.isfinite(value) else None


def sight_at(planner_input: PlannerInput) -> Sight | None:
    """The measurements for ``planner_input``'s subgoal (its target, receptacle and the category
    its interaction aims at); None without a segmentation."""
    segmentation, observation = planner_input.segmentation, planner_input.observation
    if segmentation is None or observation.depth is None:
        return None
    subgoal = planner_input.subgoal
    names = {n for n in (subgoal.target, subgoal.receptacle, subgoal.aimed_at) if n} if subgoal else set()
    height, width = segmentation.class_ids.shape
    objects = {}
    for name in sorted(names):
        seen = sight(observation, segmentation, name, MIN_PIXELS)
        if seen is None or seen.pixels < MIN_PIXELS:
            continue
        u, v = seen.pixel
        objects[name] = ObjectSight(seen.pixels, _finite(seen.range_m), _finite(seen.distance_m),
                                    round(seen.bearing_deg, 2), round(u / width, 4), round(v / height, 4))
    return Sight(objects, round(clear_ahead(planner_input), 3))
