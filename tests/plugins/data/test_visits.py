"""step_plugins.data.visits: earlier decisions counted near each marker and near the agent."""

from __future__ import annotations

from step_framework.types import Marker
from step_plugins.data.visits import VISIT_RADIUS_M, Visits, count_visits, marker_points


def test_each_place_counts_the_earlier_decisions_within_the_radius():
    markers = {1: Marker(1, (0.0, 0.0), (1.0, 0.0, 0.0)), 2: Marker(2, (0.0, 0.0), (5.0, 5.0, 0.0))}
    visited = [(1.0, VISIT_RADIUS_M), (1.0, VISIT_RADIUS_M + 0.01), (0.0, 0.0), (0.1, 0.0)]
    visits = count_visits(marker_points(markers), (0.0, 0.0), visited)
    assert visits == Visits({1: 1, 2: 0}, here=2)
    assert Visits.from_dict(visits.to_dict()) == visits
    assert count_visits({}, (0.0, 0.0), []) == Visits({}, here=0)
