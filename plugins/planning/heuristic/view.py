"""What the current view shows: the objects in it, the target, surfaces in reach (clear floor:
:func:`~step_plugins.planning.scene.clear_ahead`)."""

from __future__ import annotations

from ..scene import Sighting, sight, visible_categories
from .context import Context
from .memory import Point

#: Objects named when the chain of thought says what it sees.
LISTED_OBJECTS = 6


def objects_in_view(ctx: Context) -> list[str]:
    """The visible categories that are not structure, the largest first (at most a few)."""
    assert ctx.inp.segmentation is not None
    seen = [c for c in visible_categories(ctx.inp.segmentation) if c not in ctx.vocabulary.structural]
    return seen[:LISTED_OBJECTS]


def sight_target(ctx: Context, target: str, avoid: list[Point]) -> Sighting | None:
    """The nearest instance of ``target`` in view, away from ``avoid`` and big enough to count."""
    inp, p = ctx.inp, ctx.params
    if inp.segmentation is None:
        return None
    seen = sight(inp.observation, inp.segmentation, target, p.min_target_pixels, avoid)
    if seen is not None and seen.pixels < p.min_target_pixels:
        return None
    return seen


def surface_in_view(ctx: Context, held: str | None) -> str | None:
    """The largest visible non-structure category in reach other than the held object."""
    inp, p = ctx.inp, ctx.params
    assert inp.segmentation is not None
    for category, pixels in visible_categories(inp.segmentation).items():
        if category in ctx.vocabulary.structural or category == held or pixels < p.min_target_pixels:
            continue
        seen = sight(inp.observation, inp.segmentation, category, p.min_target_pixels)
        if seen is not None and seen.range_m <= p.reach_m:
            return category
    return None
