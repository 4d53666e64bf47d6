"""Where the subgoal's objects really are, on the map the prompt shows: the where-to-look target.

A planner that predicts where to look (FILM's semantic search policy) is supervised with the
true instance locations of train layouts, not with actions. The data engine is privileged, so
at each keyframe it knows every instance (:attr:`~.keyframe.Truth.objects`); this module
writes, for each category the subgoal names (its target and its receptacle), the pixel of every
instance's centre on the shown map image (``meta.where``). Pixels outside the image are kept
(the map is a window around the agent): a learner can clip them to the window's edge, which
still says in which direction the object lies.

The planner never reads this: it is a label, like ``meta.facts``.
"""

from __future__ import annotations

from step_plugins.vlm.pointing import shown_map_pixel

from .keyframe import Keyframe


def where_target(keyframe: Keyframe, map_size: tuple[int, int] | None) -> dict[str, list[list[float]]]:
    """``{category: [[u, v], ...]}``: every instance of the subgoal's target and receptacle, as
    pixels of the map image shown at ``map_size`` (width, height); empty without a map or a subgoal."""
    rendered, subgoal = keyframe.rendered_map, keyframe.subgoal
    if rendered is None or map_size is None or subgoal is None:
        return {}
    to_map = shown_map_pixel(rendered, map_size)
    names = sorted({n for n in (subgoal.target, subgoal.receptacle) if n})
    return {name: [list(to_map(o.center[0], o.center[1])) for o in sorted(keyframe.truth.objects,
                                                                             key=lambda o: o.instance_id)
                   if o.category == name]
            for name in names}
