"""The FMM local planner on synthetic maps, driven by a tiny grid-world that executes its moves."""

from __future__ import annotations

import math

import numpy as np
import pydantic
import pytest

from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, NavigationGoal, Observation, Pose2D, SemanticMap
from step_plugins.navigation.fmm import FmmLocalPlanner, build
from step_plugins.navigation.params import FmmParams

RES = 0.05
SIZE = 160  # 8 m x 8 m


def make_map(obstacle: np.ndarray, pose: Pose2D, categories: dict[str, np.ndarray] | None = None) -> SemanticMap:
    categories = categories or {}
    grid = np.zeros((2 + len(categories), *obstacle.shape), dtype=np.uint8)
    grid[0] = obstacle
    grid[1] = 1
    for i, mask in enumerate(categories.values()):
        grid[2 + i] = mask
    return SemanticMap(grid, tuple(categories), RES, (0.0, 0.0), pose)


def observation(pose: Pose2D, step: int, success: bool = True) -> Observation:
    return Observation(
        rgb=np.zeros((4, 4, 3), np.uint8),
        depth=np.zeros((4, 4), np.float32),
        intrinsics=np.eye(3),
        camera_to_world=np.eye(4),
        pose=pose,
        last_action_success=success,
        step=step,
    )


class GridWorld:
    """Executes MoveAhead/RotateLeft/RotateRight against a true obstacle map (0.25 m, 90°)."""

    def __init__(self, truth: np.ndarray, pose: Pose2D) -> None:
        self.truth = truth
        self.pose = pose
        self.step = 0
        self.success = True
        self.failures = 0

    def blocked(self, x: float, y: float) -> bool:
        r0, c0 = int(math.floor(y / RES)), int(math.floor(x / RES))
        return bool(self.truth[max(r0 - 2, 0) : r0 + 3, max(c0 - 2, 0) : c0 + 3].any())

    def act(self, action: str) -> Observation:
        p = self.pose
        self.step += 1
        self.success = True
        if action == "RotateLeft":
            self.pose = Pose2D(p.x, p.y, (p.heading_deg + 90) % 360)
        elif action == "RotateRight":
            self.pose = Pose2D(p.x, p.y, (p.heading_deg - 90) % 360)
        elif action == "MoveAhead":
            h = math.radians(p.heading_deg)
            nx, ny = p.x + 0.25 * math.cos(h), p.y + 0.25 * math.sin(h)
            if self.blocked(nx, ny):
                self.success = False
                self.failures += 1
            else:
                self.pose = Pose2D(nx, ny, p.heading_deg)
        else:
            raise AssertionError(action)
        return observation(self.pose, self.step, self.success)


def drive(planner, world: GridWorld, known: np.ndarray, goal: NavigationGoal, categories=None, limit: int = 200):
    obs = observation(world.pose, 0)
    actions = []
    for _ in range(limit):
        plan = planner.plan(make_map(known, world.pose, categories), goal, obs)
        if plan.status != "move":
            return plan, actions
        actions.append(plan.action)
        obs = world.act(plan.action)
    raise AssertionError(f"no answer after {limit} moves")


def fresh(**kwargs) -> FmmLocalPlanner:
    planner = FmmLocalPlanner(FmmParams(**kwargs))
    planner.reset(EpisodeSpec("e", "objectnav", ""))
    return planner


def wall_map() -> np.ndarray:
    obstacle = np.zeros((SIZE, SIZE), dtype=bool)
    obstacle[:, 78:82] = True  # a wall at x = 4 m ...
    obstacle[130:, 78:82] = False  # ... with a gap near y = 7 m
    obstacle[0:2, :] = obstacle[-2:, :] = obstacle[:, 0:2] = obstacle[:, -2:] = True
    return obstacle


def test_path_around_a_wall_reaches_the_goal():
    obstacle = wall_map()
    world = GridWorld(obstacle, Pose2D(2.0, 2.0, 0.0))
    plan, actions = drive(fresh(), world, obstacle, NavigationGoal(point=(6.0, 2.0)))
    assert plan.status == "reached"
    assert math.dist((world.pose.x, world.pose.y), (6.0, 2.0)) <= 0.25
    assert world.failures == 0  # the map was right: no bumping
    moves = actions.count("MoveAhead")
    # around the wall: up to y≈6.75, across, down again (at least 2·4.75 + 4 m = 54 moves of 0.25 m)
    assert moves >= 50


def test_enclosed_goal_is_reported_unreachable():
    obstacle = wall_map()
    obstacle[60:100, 110:112] = obstacle[60:100, 140:142] = True
    obstacle[60:62, 110:142] = obstacle[98:100, 110:142] = True  # a closed box around (6.25, 4.0)
    world = GridWorld(obstacle, Pose2D(2.0, 2.0, 0.0))
    plan, actions = drive(fresh(), world, obstacle, NavigationGoal(point=(6.25, 4.0)))
    assert plan.status == "unreachable"
    assert actions == []
    assert "walled off" in plan.message


def test_category_goal_is_reached_within_a_metre():
    obstacle = wall_map()
    fridge = np.zeros_like(obstacle)
    fridge[20:30, 120:130] = True
    obstacle |= fridge
    world = GridWorld(obstacle, Pose2D(2.0, 2.0, 90.0))
    plan, _ = drive(fresh(), world, obstacle, NavigationGoal(category="Fridge"), {"Fridge": fridge})
    assert plan.status == "reached"
    rows, cols = np.nonzero(fridge)
    centres = np.stack([(cols + 0.5) * RES, (rows + 0.5) * RES], axis=1)
    nearest = np.min(np.hypot(centres[:, 0] - world.pose.x, centres[:, 1] - world.pose.y))
    assert nearest <= 1.0 + 0.05


def test_unmapped_category_is_unreachable_with_a_reason():
    obstacle = wall_map()
    plan = fresh().plan(make_map(obstacle, Pose2D(2, 2, 0), {"Apple": np.zeros_like(obstacle)}),
                        NavigationGoal(category="Apple"), observation(Pose2D(2, 2, 0), 0))
    assert plan.status == "unreachable" and "Apple" in plan.message


def test_failed_move_records_a_collision_strip_and_goes_around():
    known = np.zeros((SIZE, SIZE), dtype=bool)
    truth = known.copy()
    truth[30:50, 58:62] = True  # a pillar the map does not know about, 1 m ahead of the agent
    world = GridWorld(truth, Pose2D(2.0, 2.0, 0.0))
    planner = fresh()
    plan, actions = drive(planner, world, known, NavigationGoal(point=(4.5, 2.0)))
    assert plan.status == "reached"
    assert 1 <= world.failures <= 3, "it should bump into the pillar, then go round it"
    assert planner.collision_points, "the failed MoveAhead should have left a collision strip"
    strip = np.array(planner.collision_points)
    assert np.all(np.abs(strip[:, 0] - 2.9) < 0.6)  # in front of where it bumped (x ≈ 2.75 + 0.25)


def test_reset_clears_collisions():
    planner = fresh()
    planner._add_collision(1.0, 1.0, 0.0)
    assert planner.collision_points
    planner.reset(EpisodeSpec("f", "objectnav", ""))
    assert planner.collision_points == []


def test_rotation_direction_follows_heading_convention():
    obstacle = np.zeros((SIZE, SIZE), dtype=bool)
    planner = fresh()
    pose = Pose2D(2.0, 2.0, 0.0)  # facing +x; goal at +y is to the left (counter-clockwise)
    plan = planner.plan(make_map(obstacle, pose), NavigationGoal(point=(2.0, 5.0)), observation(pose, 0))
    assert plan.action == "RotateLeft"
    plan = planner.plan(make_map(obstacle, pose), NavigationGoal(point=(2.0, 0.5)), observation(pose, 0))
    assert plan.action == "RotateRight"


def test_a_large_map_is_cropped_to_a_window_around_agent_and_goal():
    """Why planning stays fast on big maps (benchmarks/episode.py times it): the distance field
    is computed on a window around agent and goal, not on the whole 480² map."""
    big = np.zeros((480, 480), dtype=bool)
    big[100:400, 240:244] = True
    big[150:170, 240:244] = False  # an opening 0.5 m beside the straight line
    planner = fresh()
    pose = Pose2D(10.0, 10.0, 0.0)
    sm = SemanticMap(np.stack([big, np.ones_like(big)]).astype(np.uint8), (), RES, (0.0, 0.0), pose)
    windows = []
    field = planner._field

    def spy(semantic_map, goal_cells, tolerance_m, agent, window, *rest):
        windows.append((window[0].stop - window[0].start, window[1].stop - window[1].start))
        return field(semantic_map, goal_cells, tolerance_m, agent, window, *rest)

    planner._field = spy
    plan = planner.plan(sm, NavigationGoal(point=(13.0, 11.0)), observation(pose, 0))
    assert plan.status == "move"
    assert len(windows) == 1  # the first window already connects agent and goal
    rows, cols = windows[0]
    assert rows * cols < 0.1 * 480 * 480, windows


def test_window_grows_until_the_goal_connects():
    big = np.zeros((480, 480), dtype=bool)
    big[100:400, 240:244] = True  # the way round lies far outside the first window
    pose = Pose2D(10.0, 10.0, 0.0)
    sm = SemanticMap(np.stack([big, np.ones_like(big)]).astype(np.uint8), (), RES, (0.0, 0.0), pose)
    plan = fresh().plan(sm, NavigationGoal(point=(13.0, 11.0)), observation(pose, 0))
    assert plan.status == "move" and plan.distance_m > 10.0  # down round the wall end at y = 5 m and back


def test_params_reject_bad_values():
    with pytest.raises(pydantic.ValidationError):
        FmmParams(dilation_cells=-1)
    with pytest.raises(pydantic.ValidationError):
        FmmParams(unknown=1)


def test_category_goal_is_not_reached_through_a_wall():
    obstacle = np.zeros((SIZE, SIZE), dtype=bool)
    obstacle[:, 78:82] = True  # a wall at x = 4 m
    obstacle[150:, 78:82] = False  # the way round is far away (y > 7.5 m)
    sink = np.zeros_like(obstacle)
    sink[40:44, 84:90] = True  # just behind the wall, 0.3 m from it
    obstacle |= sink
    pose = Pose2D(3.5, 2.1, 0.0)  # 0.5 m from the wall, about 0.7 m from the sink through it
    plan = fresh().plan(make_map(obstacle, pose, {"Sink": sink}), NavigationGoal(category="Sink"), observation(pose, 0))
    assert plan.status == "move" and plan.distance_m > 5.0


def test_category_goal_on_furniture_is_reached_from_beside_it():
    obstacle = np.zeros((SIZE, SIZE), dtype=bool)
    table = np.zeros_like(obstacle)
    table[60:90, 60:90] = True  # a 1.5 m table
    apple = np.zeros_like(obstacle)
    apple[74:76, 74:76] = True  # in its middle, 0.7 m from every edge
    obstacle |= table
    world = GridWorld(obstacle, Pose2D(1.0, 1.0, 0.0))
    plan, _ = drive(fresh(), world, obstacle, NavigationGoal(category="Apple"), {"DiningTable": table, "Apple": apple})
    assert plan.status == "reached"


def test_the_rotation_step_comes_from_the_environments_public_settings_unless_set():
    assert build(FmmParams(), BuildContext(seed=0, environment_settings={"rotate_step_deg": 30.0})).rotation_step_deg == 30.0
    assert build(FmmParams(), BuildContext(seed=0)).rotation_step_deg == 90.0
    assert build(FmmParams(rotation_step_deg=45.0),
                 BuildContext(seed=0, environment_settings={"rotate_step_deg": 30.0})).rotation_step_deg == 45.0


def test_a_reused_distance_field_gives_the_same_moves_and_skips_the_fmm(monkeypatch):
    from step_plugins.navigation import fmm

    calls = []
    travel_time = fmm.skfmm.travel_time
    monkeypatch.setattr(fmm.skfmm, "travel_time", lambda *a, **k: calls.append(1) or travel_time(*a, **k))
    obstacle = wall_map()
    goal = NavigationGoal(point=(6.0, 2.0))
    runs = {}
    for reuse in (True, False):
        calls.clear()
        world = GridWorld(obstacle, Pose2D(2.0, 2.0, 0.0))
        plan, actions = drive(fresh(reuse_field=reuse), world, obstacle, goal)
        runs[reuse] = (plan.status, actions, len(calls))
    (status, actions, reused_calls), (plain_status, plain_actions, plain_calls) = runs[True], runs[False]
    assert (status, actions) == (plain_status, plain_actions) and status == "reached"
    # the map never changes here: a turn on the spot repeats the field of the call before
    assert 0 < reused_calls <= plain_calls - (len(actions) - actions.count("MoveAhead"))


def test_a_narrow_band_march_keeps_every_value_it_reaches():
    """skfmm's narrow band stops the one march early: each cell it froze has the whole march's
    value (the band planner relies on this, not on the band's edge being a level line)."""
    from step_plugins.navigation import fmm

    rng = np.random.default_rng(7)
    for _ in range(20):
        free = rng.random((60, 70)) > 0.25
        targets = np.zeros_like(free)
        targets[rng.integers(0, 60), rng.integers(0, 70)] = True
        free |= targets
        slow = rng.random(free.shape) > 0.8
        planner = fresh(reuse_field=False)
        whole, _ = planner._distance(free, targets, slow)
        band, marched = planner._distance(free, targets, slow, 15.0)
        reached = np.isfinite(band)
        assert marched == 15.0 and 0 < reached.sum() < np.isfinite(whole).sum()
        assert np.array_equal(band[reached], whole[reached])


@pytest.mark.parametrize("margin", [0.5, 24.0])
def test_the_banded_march_gives_the_same_moves_as_the_whole_window(monkeypatch, margin):
    """With a margin too small for the move's reads (0.5), each call falls back to the whole
    window; with the default most calls stop early. Both move as the whole march does."""
    from step_plugins.navigation import fmm

    bands = []
    travel_time = fmm.skfmm.travel_time
    monkeypatch.setattr(fmm.skfmm, "travel_time", lambda *a, **k: bands.append(k["narrow"]) or travel_time(*a, **k))
    obstacle = wall_map()
    goal = NavigationGoal(point=(6.0, 2.0))
    runs = {}
    for band_margin in (margin, 0.0):
        bands.clear()
        world = GridWorld(obstacle, Pose2D(2.0, 2.0, 0.0))
        plan, actions = drive(fresh(reuse_field=False, band_margin=band_margin), world, obstacle, goal)
        runs[band_margin] = (plan.status, actions, list(bands))
    assert runs[margin][:2] == runs[0.0][:2] and runs[0.0][0] == "reached"
    assert set(runs[0.0][2]) == {0.0}
    banded, whole_again = sum(b > 0 for b in runs[margin][2]), runs[margin][2].count(0.0)
    if margin < 1:
        assert whole_again >= banded - 1  # nearly every narrow march is marched again
    else:
        assert banded > 0.8 * len(runs[0.0][1]) and whole_again < 0.2 * banded
