"""Where a planner has been: how many of its earlier decisions were taken near each marker.

A planner that forgets where it searched walks in circles: the same inputs give the same
choice. The heuristic keeps the places it walked to and penalises a marker near them; this is
the same fact as an input a network can read. One definition serves the data engine (from the
positions of a trajectory's earlier keyframes) and a planner at inference (from the poses of
its own earlier calls).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from step_framework.types import Marker, PlannerInput, Pose2D

#: A decision counts as taken near a place within this floor distance (m).
VISIT_RADIUS_M: float = 0.75


@dataclass(frozen=True)
class Visits:
    """How many earlier decisions were taken within :data:`VISIT_RADIUS_M` of each marker's floor
    point (marker id -> count) and of the agent's own position (``here``)."""

    markers: dict[int, int]
    here: int

    def to_dict(self) -> dict:
        """JSON-ready (``meta.visits``); :meth:`from_dict` restores it."""
        return {"markers": {str(k): v for k, v in sorted(self.markers.items())}, "here": self.here}

    @classmethod
    def from_dict(cls, data: Mapping) -> Visits:
        return cls({int(k): int(v) for k, v in data["markers"].items()}, int(data["here"]))


def _near(x: float, y: float, visited: Sequence[tuple[float, float]]) -> int:
    return sum(1 for vx, vy in visited if math.hypot(vx - x, vy - y) <= VISIT_RADIUS_M)


def count_visits(points: Mapping[int, tuple[float, float]], here: tuple[float, float],
                 visited: Sequence[tuple[float, float]]) -> Visits:
    """:class:`Visits` of the floor points ``points`` (marker id -> (x, y)) and of ``here``, given
    the positions of the earlier decisions, ``visited``."""
    return Visits({marker_id: _near(x, y, visited) for marker_id, (x, y) in points.items()}, _near(*here, visited))


def marker_points(markers: Mapping[int, Marker]) -> dict[int, tuple[float, float]]:
    """Each marker's floor point (x, y)."""
    return {marker_id: (float(m.world[0]), float(m.world[1])) for marker_id, m in markers.items()}


def floor_xy(pose: Pose2D) -> tuple[float, float]:
    """The floor position (x, y) of a pose: what a decision's visit records."""
    return (pose.x, pose.y)


def visits_at(planner_input: PlannerInput, visited: Sequence[tuple[float, float]]) -> Visits:
    """The :class:`Visits` of a decision: its markers and its pose against ``visited``."""
    return count_visits(marker_points(planner_input.markers), floor_xy(planner_input.observation.pose), visited)
