"""The sapien environment with the first subgoal's object moved elsewhere in the same layout
(used to show that the on-policy teacher's labels do not depend on where an unseen object is).

``sapien_moved`` resets an episode as ``sapien`` does, then moves the object the first subgoal
walks to into a free place of the receptacle farthest from where it was, out of the first view.
"""

from __future__ import annotations

import math

from step_framework import hookimpl
from step_plugins.sapien_env.environment import SapienEnvironment
from step_plugins.sapien_env.params import SapienEnvParams
from step_plugins.sapien_env.scene import cap_render_threads
from step_plugins.sapien_env.vocabulary import MOVABLE_RECEPTACLES, OBJECT_RECEPTACLES
from step_plugins.sapien_env.world import ActionResult, ObjectState


class MovedTarget(SapienEnvironment):
    """Moves the first subgoal's object after every reset (the rest of the episode is unchanged)."""

    def reset(self, episode):
        super().reset(episode)
        world = self.sim.world
        obj = episode.info["task"]["subgoal_ids"][0]
        if obj not in world.objects:
            raise ValueError(f"episode {episode.episode_id}: the first subgoal's target is not a movable object")
        x0, y0, _, _ = world.pose(obj)
        category = world.inst(obj).category
        places = [i.iid for i in world.layout.instances.values()
                  if i.category in OBJECT_RECEPTACLES[category] and i.category not in MOVABLE_RECEPTACLES
                  and i.iid not in world.objects and i.iid not in world.is_open and i.iid != world.receptacle_of(obj)
                  and world.free_slots(i.iid, obj)]
        for place in sorted(places, key=lambda r: -math.hypot(world.inst(r).x - x0, world.inst(r).y - y0)):
            world.objects[obj] = ObjectState(place, world.free_slots(place, obj)[0], 0.0)
            self.sim._dirty = True
            if not world.is_visible(obj):
                return self._observation(ActionResult(True))
        raise ValueError(f"episode {episode.episode_id}: no place out of view for the {category}")


def build(params: SapienEnvParams, context) -> MovedTarget:
    cap_render_threads(context.threads)
    return MovedTarget(params)


@hookimpl
def step_register_stages(registry) -> None:
    registry.add("environment", "sapien_moved", build, params=SapienEnvParams,
                 summary="sapien with the first target moved elsewhere (tests only)")
