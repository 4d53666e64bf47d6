"""Eq. 9 labels, subgoal tracking and the decision chain, on hand-made trajectories."""

from __future__ import annotations

from step_framework.types import Decision, Marker, Pose2D, Subgoal
from step_plugins.data.labels import ExpertStep, SubgoalTracker, decision_chain, marker_label

AHEAD = Decision(kind="base_action", action="MoveAhead")
LEFT = Decision(kind="base_action", action="RotateLeft")
PICKUP = Decision(kind="interaction", action="PickupObject", target="Apple")


def _markers(*points: tuple[float, float]) -> dict[int, Marker]:
    return {i + 1: Marker(i + 1, (0.0, 0.0), (x, y, 0.0)) for i, (x, y) in enumerate(points)}


def _walk(decisions: list[Decision], markers: dict[int, Marker], subgoals: list[int] | None = None):
    """Steps along +x (0.25 m per MoveAhead); every step sees ``markers``."""
    poses = [Pose2D(0.0, 0.0, 0.0)]
    steps = []
    for t, d in enumerate(decisions):
        steps.append(ExpertStep(t, poses[-1], d, subgoals[t] if subgoals else 0, markers))
        p = poses[-1]
        poses.append(Pose2D(p.x + 0.25, p.y, p.heading_deg) if d is AHEAD else Pose2D(p.x, p.y, p.heading_deg + 90))
    return steps, poses


def test_the_farthest_marked_future_pose_within_the_window_wins():
    markers = _markers((0.5, 0.0), (1.0, 0.05), (1.75, 0.0))
    steps, poses = _walk([AHEAD] * 8, markers)
    assert marker_label(steps, poses, 0, lookahead=8, tolerance_m=0.3, min_distance_m=0.2) == (3, 8)
    # pose 8 (2.0 m) is 0.25 m from marker 3; a shorter window ends at pose 5 (1.25 m), near marker 2
    assert marker_label(steps, poses, 0, lookahead=5, tolerance_m=0.3, min_distance_m=0.2) == (2, 5)


def test_no_marker_near_any_future_pose_gives_none():
    steps, poses = _walk([AHEAD] * 4, _markers((0.0, 3.0)))
    assert marker_label(steps, poses, 0, 8, 0.3, 0.2) is None


def test_a_turn_on_the_spot_is_not_a_walk_to_the_nearest_marker():
    steps, poses = _walk([LEFT, LEFT], _markers((0.25, 0.0)))
    assert marker_label(steps, poses, 0, 8, 0.3, 0.2) is None


def test_the_window_ends_at_an_interaction_and_at_the_subgoal_boundary():
    markers = _markers((0.5, 0.0), (1.0, 0.0))
    steps, poses = _walk([AHEAD, AHEAD, PICKUP, AHEAD, AHEAD], markers)
    assert marker_label(steps, poses, 0, 8, 0.3, 0.2) == (1, 2)
    steps, poses = _walk([AHEAD] * 6, markers, subgoals=[0, 0, 1, 1, 1, 1])
    assert marker_label(steps, poses, 0, 8, 0.3, 0.2) == (1, 2)


def test_tracker_matches_interactions_to_subgoals_and_passes_navigation():
    subgoals = [Subgoal("navigate", "Apple"), Subgoal("pickup", "Apple"), Subgoal("navigate", "Fridge"),
                Subgoal("put", "Apple", "Fridge")]
    tracker = SubgoalTracker(subgoals)
    assert tracker.current == 0
    assert tracker.match(PICKUP) == 1
    tracker.complete(1)
    assert tracker.current == 2
    put = Decision(kind="interaction", action="PutObject", target="Fridge")
    assert tracker.match(put) == 3
    tracker.complete(3)
    assert tracker.done()
    assert SubgoalTracker(subgoals).match(Decision(kind="interaction", action="SliceObject", target="Apple")) is None


def test_decision_chain_jumps_by_the_lookahead_after_a_marker():
    marker = Decision(kind="marker", marker_id=2)
    stop = Decision(kind="stop")
    keyed = [(0, marker, 3), (1, AHEAD, None), (2, AHEAD, None), (3, LEFT, None), (4, stop, None), (4, PICKUP, None)]
    assert decision_chain(keyed) == [0, 3, 4, 5]


def test_an_interaction_carries_out_the_subgoal_it_aims_at():
    subgoals = [Subgoal("put", "Knife"), Subgoal("put", "Apple", "Fridge")]
    put_down, to_fridge = (Decision(kind="interaction", action="PutObject", target=t) for t in ("Knife", "Fridge"))
    assert [SubgoalTracker(subgoals).match(d) for d in (put_down, to_fridge)] == [0, 1]
    assert [s.aimed_at for s in subgoals] == ["Knife", "Fridge"]
