"""The sapien environment through the core protocol: determinism, conventions, rules in the renderer."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from step_framework.runner import build_stages, close_stages, prepare
from step_framework.stages import Environment, public_info_keys
from step_framework.types import Action, FailureCode
from step_plugins.sapien_env import layout
from step_plugins.sapien_env.environment import SapienEnvironment
from step_plugins.sapien_env.vocabulary import CATEGORIES, VOCABULARY

ROOT = Path(__file__).resolve().parents[3]


def test_protocol_and_vocabulary(env):
    assert isinstance(env, Environment)
    vocabulary = env.vocabulary()
    assert vocabulary is VOCABULARY and vocabulary.categories == CATEGORIES
    assert vocabulary.station("clean") == "Sink" and vocabulary.tools("clean") == {"Sink", "Faucet"}
    assert [s.action for s in vocabulary.expand("heat", "Mug")][:3] == ["navigate", "open", "put"]
    assert vocabulary.expand("heat", "Mug")[2].target == "Mug"


def test_same_seed_gives_the_same_episodes(small_params, episodes):
    again = SapienEnvironment(small_params).episodes()
    assert [e.to_dict() for e in again] == [e.to_dict() for e in episodes]
    assert {e.task_type for e in episodes} == set(small_params.task_types)
    for e in episodes:
        assert e.subgoals and e.expert_length and e.expert_length > 0 and e.step_instructions
        assert len(e.info["goal_conditions"]) >= 1


def test_same_episode_renders_byte_identical_frames(env, episodes, small_params):
    first = env.reset(episodes[2])
    env.step(Action("RotateLeft"))
    second = env.reset(episodes[2])
    assert first.rgb.tobytes() == second.rgb.tobytes()
    assert first.depth.tobytes() == second.depth.tobytes()
    assert np.array_equal(first.instance_ids, second.instance_ids)
    other = SapienEnvironment(small_params)
    other._episodes = episodes
    third = other.reset(episodes[2])
    assert first.rgb.tobytes() == third.rgb.tobytes()
    other.close()


def test_observation_follows_the_framework_conventions(env, episodes):
    obs = env.reset(episodes[0])
    h, w = obs.rgb.shape[:2]
    assert (h, w) == (240, 320) and obs.rgb.dtype == np.uint8
    assert obs.depth.dtype == np.float32 and obs.instance_ids.dtype == np.int32
    assert {"Floor", "Wall"} <= set(obs.instance_categories.values())
    assert set(obs.instance_categories.values()) <= set(CATEGORIES)
    assert obs.last_action_success and obs.step == 0 and obs.held_object is None
    # extrinsics agree with SAPIEN's own camera (OpenGL frame -> OpenCV frame)
    cam = env.sim.renderer.camera
    gl_to_cv = np.diag([1.0, -1.0, -1.0, 1.0])
    assert np.allclose(cam.get_model_matrix() @ gl_to_cv, obs.camera_to_world, atol=1e-5)
    corner_to_centre = np.array([[0, 0, -0.5], [0, 0, -0.5], [0, 0, 0]])  # pixel centres at integers
    assert np.allclose(cam.get_intrinsic_matrix() + corner_to_centre, obs.intrinsics, atol=1e-3)
    # floor pixels back-project onto z = 0
    floor_ids = [i for i, c in obs.instance_categories.items() if c in ("Floor", "Carpet")]
    for _ in range(4):  # turn until a good part of the view is floor
        rows, cols = np.nonzero(np.isin(obs.instance_ids, floor_ids) & (obs.depth > 0))
        if len(rows) > 2000:
            break
        obs = env.step(Action("RotateLeft"))
    assert len(rows) > 2000
    z = obs.depth[rows, cols]
    rays = np.linalg.inv(obs.intrinsics) @ np.stack([cols, rows, np.ones_like(z)])
    world = obs.camera_to_world[:3, :3] @ (rays * z) + obs.camera_to_world[:3, 3:4]
    assert np.percentile(np.abs(world[2] - 0.0), 95) < 0.01
    assert abs(obs.pose.x - obs.camera_to_world[0, 3]) < 1e-9


def test_move_ahead_into_a_wall_fails_and_does_not_move(env, episodes):
    env.reset(episodes[0])
    world = env.sim.world
    free = world.layout.free_lattice()
    r, c = np.argwhere(free)[0]  # lowest free row: the wall is to the south
    world.agent.x, world.agent.y, world.agent.heading = float(c) * layout.GRID, float(r) * layout.GRID, 270.0
    obs = env.step(Action("MoveAhead"))
    assert not obs.last_action_success and obs.last_action_message
    assert (obs.pose.x, obs.pose.y) == (float(c) * layout.GRID, float(r) * layout.GRID)
    obs = env.step(Action("RotateLeft"))
    assert obs.last_action_success and obs.pose.heading_deg == 0.0


def test_interactions_need_a_visible_target_and_masks_pick_the_largest_instance(env, episodes):
    obs = env.reset(episodes[0])
    visible = set(np.unique(obs.instance_ids)) - {0}
    assert set(obs.instance_categories) <= visible | {0}  # only what this frame shows
    hidden = [i for i in env.sim.world.objects if i not in visible]
    failed = env.step(Action("PickupObject", object_id=hidden[0]))
    assert not failed.last_action_success and failed.last_action_failure is FailureCode.NOT_VISIBLE
    no_target = env.step(Action("OpenObject"))
    assert not no_target.last_action_success and no_target.last_action_failure is FailureCode.NO_TARGET
    counts = {i: int((obs.instance_ids == i).sum()) for i in visible}
    structure = [i for i in visible if obs.instance_categories[i] in ("Floor", "Carpet", "Wall")]
    things = [i for i in visible if i not in structure]
    if things:
        target = max(things, key=counts.get)
        mask = np.isin(obs.instance_ids, [target, *structure])
        assert env.sim.resolve_target(Action("OpenObject", mask=mask)) == target


def test_rendered_fridge_is_an_articulation_that_opens(env, episodes):
    for episode in episodes:
        env.reset(episode)
        fridges = [i for i, inst in env.sim.layout.instances.items() if inst.category == "Fridge"]
        if fridges:
            break
    handle = env.sim.renderer.handles[fridges[0]]
    door = handle.articulation.links[1].entity
    before = door.pose.q.copy()
    env.sim.world.is_open[fridges[0]] = True
    env.sim.renderer.sync(env.sim.world)
    assert not np.allclose(before, door.pose.q)
    env.sim.world.is_open[fridges[0]] = False


def test_debug_helpers(env, episodes):
    env.reset(episodes[0])
    image = env.top_down_image(px_per_m=20)
    assert image.ndim == 3 and image.dtype == np.uint8
    occ = env.ground_truth_occupancy(0.05, (-1.0, -1.0), (300, 300))
    assert occ.shape == (300, 300) and occ.any() and not occ.all()


def test_foreign_episodes_are_refused_with_a_clear_message(env):
    import pytest

    from step_framework.types import EpisodeSpec

    with pytest.raises(ValueError, match="not made by the sapien environment"):
        env.reset(EpisodeSpec("x", "objectnav", "Find the sofa."))


def test_stages_see_only_what_the_environment_declares_public(env, episodes):
    obs = env.reset(episodes[0])
    assert obs.without_ground_truth(public_info_keys(env)).info == {"episode_id": episodes[0].episode_id}
    assert env.public_settings() == {"rotate_step_deg": 90.0}
    for spec in episodes:  # the public episode names no generator seed
        public, seeds = spec.public(), (spec.info["layout_seed"], spec.info["object_seed"], spec.seed)
        assert public.seed not in seeds and not any(str(seed) in public.scene_id for seed in seeds[:2])
        assert public.scene_id.startswith("scene-") and spec.scene_id == f"layout-{spec.info['layout_seed']}"


def test_the_fmm_planner_turns_by_the_rotation_step_the_environment_makes_public():
    plugins, loaded = prepare(ROOT / "recipes" / "full.yaml", ["environment.params.rotate_step_deg=30"])
    stages = build_stages(loaded.recipe, plugins)
    try:
        assert stages.local_planner.rotation_step_deg == 30.0
    finally:
        close_stages(stages)
