"""The instances a decomposition that is not the episode's own refers to.

A planner evaluated with a task decomposer (the rules parser) works from that decomposer's
subgoals, which need not be the episode's ground-truth ones: "put a clean sponge on the counter"
parses to ``navigate DishSponge, pickup DishSponge, ...`` while the ground truth, whose sponge
lies in a closed fridge, reads ``navigate Fridge, open Fridge, pickup DishSponge, close Fridge,
...``. For the expert to advise on such a decomposition (an on-policy round that trains the
planner on the subgoals it will be evaluated with), each of its subgoals needs the instance it
is about. :func:`aligned_instances` finds it:

1. the next ground-truth subgoal, in order, with the same action on the same category (a put
   also with the same object): its instance;
2. else an instance of that category that some ground-truth subgoal acts on (the navigation to
   the sponge gets the sponge the ground truth picks up);
3. else the instance of that category nearest to the agent;
4. else none (the parser named a category the scene does not have, or a put without its
   receptacle): that subgoal and every one after it get no advice (:data:`UNALIGNED`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from step_framework.types import Subgoal

from .world import World

#: A subgoal as the expert reads it: (action, target, receptacle).
Step = tuple[str, str | None, str | None]
#: Advice reason for a subgoal at or after the first one :func:`aligned_instances` could not place.
UNALIGNED = "unaligned"


def aligned_instances(world: World, truth: Sequence[Step], truth_ids: Sequence[int],
                      subgoals: Sequence[Subgoal]) -> list[int | None]:
    """The instance each of ``subgoals`` refers to (None: none found), given the episode's
    ground-truth subgoals ``truth`` and their instances ``truth_ids`` (see the module docstring)."""
    out: list[int | None] = []
    cursor = 0
    for subgoal in subgoals:
        # a put's instance is its receptacle: one the parser did not name cannot be placed
        category = None if subgoal.action == "put" and not subgoal.receptacle else subgoal.aimed_at
        if category is None:
            out.append(None)
            continue
        match = next((k for k in range(cursor, len(truth))
                      if truth[k][0] == subgoal.action and world.inst(truth_ids[k]).category == category
                      and (subgoal.action != "put" or truth[k][1] == subgoal.target)), None)
        if match is not None:
            out.append(truth_ids[match])
            cursor = match + 1
            continue
        used = next((iid for iid in truth_ids if world.inst(iid).category == category), None)
        if used is not None:
            out.append(used)
            continue
        a = world.agent
        nearest = min(((math.hypot(i.x - a.x, i.y - a.y), i.iid) for i in world.layout.instances.values()
                       if i.category == category), default=None)
        out.append(nearest[1] if nearest else None)
    return out


def aligned_prefix(ids: Sequence[int | None]) -> int:
    """How many leading subgoals have an instance (advice is given for those only)."""
    return next((k for k, iid in enumerate(ids) if iid is None), len(ids))
