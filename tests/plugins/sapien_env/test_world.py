"""Interaction and state rules on the world (visibility given directly, no rendering)."""

from __future__ import annotations

import numpy as np
import pytest

from step_plugins.sapien_env import layout
from step_plugins.sapien_env.tasks import goal_conditions
from step_plugins.sapien_env.world import AgentState, World


@pytest.fixture
def kitchen_world() -> World:
    for seed in range(40):  # a layout whose kitchen has every appliance and at least a knife and an apple
        lay = layout.generate(seed, 2)
        cats = [i.category for i in lay.instances.values()]
        if all(c in cats for c in ("Fridge", "Microwave", "Sink", "Faucet", "Knife", "Apple", "CounterTop")):
            world = World.from_layout(lay, AgentState(0.0, 0.0, 0.0, 30.0))
            if not world.contents(first(world, "Sink")) and not world.contents(first(world, "Microwave")):
                return world
    raise AssertionError("no suitable kitchen in 40 seeds")


def first(world: World, category: str) -> int:
    return min(i.iid for i in world.layout.instances.values() if i.category == category)


def stand_near(world: World, iid: int) -> None:
    """Put the agent on the free lattice point closest to ``iid`` and let it see everything."""
    free = np.argwhere(world.layout.free_lattice())
    best = min(free, key=lambda rc: world_distance(world, iid, rc))
    world.agent.x, world.agent.y = float(best[1]) * layout.GRID, float(best[0]) * layout.GRID
    world.visible_pixels = {i: 100 for i in world.layout.instances}


def world_distance(world: World, iid: int, rc) -> float:
    old = world.agent.x, world.agent.y
    world.agent.x, world.agent.y = float(rc[1]) * layout.GRID, float(rc[0]) * layout.GRID
    d = world.distance_to(iid)
    world.agent.x, world.agent.y = old
    return d


def act(world: World, name: str, iid: int):
    failure = world.check_target(iid, name)
    if failure is not None:
        return failure
    method = {
        "PickupObject": lambda: world.pickup(iid), "PutObject": lambda: world.put(iid),
        "OpenObject": lambda: world.open_close(iid, True), "CloseObject": lambda: world.open_close(iid, False),
        "ToggleObjectOn": lambda: world.toggle(iid, True), "ToggleObjectOff": lambda: world.toggle(iid, False),
        "SliceObject": lambda: world.slice(iid),
    }[name]
    result = method()
    world.apply_rules()
    return result


def pick(world: World, category: str) -> int:
    iid = first(world, category)
    if world.enclosed(iid):
        world.is_open[world.receptacle_of(iid)] = True
    stand_near(world, iid)
    assert act(world, "PickupObject", iid).success
    return iid


def test_out_of_reach_and_not_visible_fail_with_a_message(kitchen_world):
    w = kitchen_world
    apple = first(w, "Apple")
    stand_near(w, apple)
    w.visible_pixels = {}
    result = act(w, "PickupObject", apple)
    assert not result.success and "not visible" in result.message
    free = np.argwhere(w.layout.free_lattice())
    far = max(free, key=lambda rc: world_distance(w, apple, rc))
    w.agent.x, w.agent.y = float(far[1]) * layout.GRID, float(far[0]) * layout.GRID
    w.visible_pixels = {apple: 100}
    result = act(w, "PickupObject", apple)
    assert not result.success and "out of reach" in result.message
    assert w.held is None


def test_slice_needs_a_knife(kitchen_world):
    w = kitchen_world
    apple = first(w, "Apple")
    if w.enclosed(apple):
        w.is_open[w.receptacle_of(apple)] = True
    stand_near(w, apple)
    result = act(w, "SliceObject", apple)
    assert not result.success and "knife" in result.message
    knife = pick(w, "Knife")
    stand_near(w, apple)
    assert act(w, "SliceObject", apple).success and apple in w.sliced
    assert w.held == knife
    again = act(w, "SliceObject", apple)
    assert not again.success and "already" in again.message


def test_put_into_a_closed_fridge_fails_and_a_closed_fridge_cools(kitchen_world):
    w = kitchen_world
    fridge = first(w, "Fridge")
    apple = pick(w, "Apple")
    stand_near(w, fridge)
    result = act(w, "PutObject", fridge)
    assert not result.success and "closed" in result.message and w.held == apple
    assert act(w, "OpenObject", fridge).success
    assert act(w, "PutObject", fridge).success and w.receptacle_of(apple) == fridge
    assert apple not in w.cold
    assert act(w, "CloseObject", fridge).success
    assert apple in w.cold
    assert not act(w, "PickupObject", apple).success  # inside a closed fridge


def test_microwave_heats_only_when_closed_and_on(kitchen_world):
    w = kitchen_world
    microwave = first(w, "Microwave")
    apple = pick(w, "Apple")
    stand_near(w, microwave)
    assert act(w, "OpenObject", microwave).success
    assert act(w, "PutObject", microwave).success
    result = act(w, "ToggleObjectOn", microwave)
    assert not result.success and "close" in result.message
    assert act(w, "CloseObject", microwave).success and apple not in w.hot
    assert act(w, "ToggleObjectOn", microwave).success and apple in w.hot
    assert act(w, "OpenObject", microwave).success and not w.is_on[microwave]


def test_running_faucet_cleans_what_is_in_its_sink(kitchen_world):
    w = kitchen_world
    sink = first(w, "Sink")
    faucet = next(i.iid for i in w.layout.instances.values() if i.faucet_of == sink)
    apple = pick(w, "Apple")
    stand_near(w, sink)
    assert act(w, "ToggleObjectOn", faucet).success
    assert apple not in w.clean  # held, not in the sink
    assert act(w, "ToggleObjectOff", faucet).success
    assert act(w, "PutObject", sink).success
    assert apple not in w.clean
    assert act(w, "ToggleObjectOn", faucet).success and apple in w.clean


def test_one_object_at_a_time_and_held_objects_move_with_the_agent(kitchen_world):
    w = kitchen_world
    apple = pick(w, "Apple")
    knife = first(w, "Knife")
    stand_near(w, knife)
    result = act(w, "PickupObject", knife)
    assert not result.success and "hands are full" in result.message
    before = w.pose(apple)
    w.agent.heading = (w.agent.heading + 90) % 360
    assert w.pose(apple)[:2] != before[:2]


def test_collisions_block_moves_into_walls(kitchen_world):
    w = kitchen_world
    free = w.layout.free_lattice()
    r, c = np.argwhere(free)[0]  # lowest row: a wall lies to the south (heading 270)
    w.agent.x, w.agent.y, w.agent.heading = float(c) * layout.GRID, float(r) * layout.GRID, 270.0
    result = w.move_ahead()
    assert not result.success and "blocked" in result.message
    assert (w.agent.x, w.agent.y) == (float(c) * layout.GRID, float(r) * layout.GRID)


def test_goal_conditions_count_like_alfred(kitchen_world):
    w = kitchen_world
    apple = pick(w, "Apple")
    counter = first(w, "CounterTop")
    slots = {"obj": "Apple", "recep": "CounterTop", "sliced": False}
    assert goal_conditions(w, "pick_and_place_simple", slots) == (0, 1)
    stand_near(w, counter)
    assert act(w, "PutObject", counter).success
    assert goal_conditions(w, "pick_and_place_simple", slots) == (1, 1)
    assert goal_conditions(w, "pick_clean_then_place_in_recep", slots) == (1, 3)  # placed, not clean
    assert goal_conditions(w, "pick_and_place_simple", {**slots, "sliced": True}) == (0, 2)
    assert goal_conditions(w, "look_at_obj_in_light", {"obj": "Apple", "lamp": "FloorLamp"}) == (0, 2)


def test_objectnav_needs_distance_and_visibility(kitchen_world):
    w = kitchen_world
    fridge = first(w, "Fridge")
    stand_near(w, fridge)
    assert goal_conditions(w, "objectnav", {"obj": "Fridge"}) == (1, 1)
    w.visible_pixels = {}
    assert goal_conditions(w, "objectnav", {"obj": "Fridge"}) == (0, 1)


def test_condition_names_match_the_counts(kitchen_world):
    from step_plugins.sapien_env.tasks import TASK_TYPES, condition_names

    slots = {"obj": "Apple", "recep": "CounterTop", "mrecep": "Bowl", "lamp": "FloorLamp"}
    for task_type in TASK_TYPES:
        for sliced in (False, True):
            if task_type == "objectnav" and sliced:
                continue
            s = {**slots, "sliced": sliced}
            assert len(condition_names(task_type, s)) == goal_conditions(kitchen_world, task_type, s)[1]


def test_reach_is_measured_from_the_camera_to_the_nearest_point_of_the_box(kitchen_world):
    """AI2-THOR's rule: camera position (eye height) to the object's nearest point, ≤ 1.5 m."""
    w = kitchen_world
    apple = first(w, "Apple")
    lo, hi = w.aabb(apple)
    w.agent.x, w.agent.y = float(hi[0]) + 0.3, float(lo[1] + hi[1]) / 2
    below = w.eye_height - float(hi[2])  # the apple lies below the eye
    assert below > 0 and w.distance_to(apple) == pytest.approx(float(np.hypot(0.3, below)))
    w.agent.x = float(hi[0]) + 1.4  # close on the floor, too far from the eye
    assert np.hypot(1.4, below) > w.reach_m and w.distance_to(apple) > w.reach_m
