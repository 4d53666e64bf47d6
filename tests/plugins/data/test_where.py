"""The where-to-look target the data engine stores (meta.where): every instance of the subgoal's
categories, where it really is, as a pixel of the map the prompt shows."""

from __future__ import annotations

import numpy as np

from step_framework.types import EpisodeSpec, Observation, PlannerInput, Pose2D, RenderedMap, SceneObject, Subgoal
from step_plugins.data.keyframe import Keyframe, Truth
from step_plugins.perception.asm import world_to_pixel_affine
from step_plugins.sapien_env.vocabulary import VOCABULARY
from step_plugins.data.where import where_target

# agent at (1, 2) facing +y (world north): heading-up, so north is up on the map
POSE = Pose2D(1.0, 2.0, 90.0)
MUG_AHEAD = SceneObject(4, "Mug", (0.9, 4.9, 0.8), (1.1, 5.1, 0.9))  # 3 m straight ahead
MUG_FAR = SceneObject(9, "Mug", (8.9, 1.9, 0.8), (9.1, 2.1, 0.9))  # 8 m to the right: outside the 12 m window
SINK = SceneObject(2, "Sink", (-1.2, 1.8, 0.8), (-0.8, 2.2, 0.9))  # 2 m to the left
APPLE = SceneObject(5, "Apple", (1.0, 1.0, 0.0), (1.2, 1.2, 0.1))


def _keyframe(subgoal: Subgoal, with_map: bool = True) -> Keyframe:
    episode = EpisodeSpec("e0", "pick_and_place_simple", "Put a mug in the sink.", subgoals=(subgoal,))
    observation = Observation(np.zeros((48, 64, 3), np.uint8), np.zeros((48, 64), np.float32), np.eye(3), np.eye(4), POSE)
    rendered = RenderedMap(np.zeros((480, 480, 3), np.uint8), [],
                           world_to_pixel_affine((POSE.x, POSE.y), POSE.heading_deg, 12.0, 480, True)) if with_map else None
    planner_input = PlannerInput(episode.instruction, observation, episode.public(), subgoal=subgoal,
                                 subgoals=episode.subgoals, rendered_map=rendered)
    truth = Truth(POSE, (MUG_FAR, SINK, APPLE, MUG_AHEAD), {})
    return Keyframe(episode, 0, 0, planner_input, truth, VOCABULARY)


def test_each_instance_of_the_target_and_receptacle_lands_where_it_is_on_the_shown_map():
    where = where_target(_keyframe(Subgoal("put", "Mug", "Sink")), (240, 240))  # the map shown at half size
    assert sorted(where) == ["Mug", "Sink"]  # the apple is no category of the subgoal
    ahead, far = where["Mug"]  # in instance-id order
    assert np.allclose(ahead, [119.75, 119.75 - 3.0 * 20], atol=0.01)  # 20 shown px per m, up is ahead
    assert far[0] > 240 and np.isclose(far[1], 119.75, atol=0.01)  # outside the window, to the right: kept
    assert np.allclose(where["Sink"][0], [119.75 - 2.0 * 20, 119.75], atol=0.01)


def test_no_map_or_no_subgoal_gives_no_target():
    assert where_target(_keyframe(Subgoal("navigate", "Mug"), with_map=False), None) == {}
    assert where_target(_keyframe(Subgoal("navigate", "Kettle")), (480, 480)) == {"Kettle": []}
