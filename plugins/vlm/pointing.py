"""Where things are in the prompt's images: markers on the view and the map, labels, the agent.

A pointing planner (one that scores each marker from features at its pixel) needs the pixel
of every marker in the view image and on the Annotated Semantic Map, and the pixel of every
map label, all in the coordinates of the images the prompt actually shows (downscaled by
:func:`~step_plugins.vlm.prompts.build_prompt`). :func:`prompt_points` computes them from a
:class:`~step_framework.types.PlannerInput`; the STEP-CoT data engine stores them with each
Stream A sample, and a planner computes the same at run time, so training and inference read
one definition.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from step_framework.types import PlannerInput, RenderedMap


@dataclass(frozen=True)
class PromptPoints:
    """Pixels (u, v) = (column, row) in the shown view and map images.

    Attributes:
        view_size: (width, height) of the shown view image, or None when none is shown.
        map_size: (width, height) of the shown map image, or None.
        view_markers: marker id -> pixel in the view image.
        map_markers: marker id -> pixel on the map image (markers lie on the floor).
        map_labels: (category, u, v) of each label's anchor (the labelled region) on the map.
        map_agent: the agent's pixel on the map image.
    """

    view_size: tuple[int, int] | None = None
    map_size: tuple[int, int] | None = None
    view_markers: dict[int, tuple[float, float]] = field(default_factory=dict)
    map_markers: dict[int, tuple[float, float]] = field(default_factory=dict)
    map_labels: tuple[tuple[str, float, float], ...] = ()
    map_agent: tuple[float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (marker ids become string keys); :meth:`from_dict` restores it exactly."""
        return {
            "view_size": list(self.view_size) if self.view_size else None,
            "map_size": list(self.map_size) if self.map_size else None,
            "view_markers": {str(k): list(p) for k, p in sorted(self.view_markers.items())},
            "map_markers": {str(k): list(p) for k, p in sorted(self.map_markers.items())},
            "map_labels": [list(label) for label in self.map_labels],
            "map_agent": list(self.map_agent) if self.map_agent else None,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PromptPoints:
        """Inverse of :meth:`to_dict`."""
        return cls(
            view_size=tuple(data["view_size"]) if data.get("view_size") else None,
            map_size=tuple(data["map_size"]) if data.get("map_size") else None,
            view_markers={int(k): (float(u), float(v)) for k, (u, v) in data.get("view_markers", {}).items()},
            map_markers={int(k): (float(u), float(v)) for k, (u, v) in data.get("map_markers", {}).items()},
            map_labels=tuple((str(c), float(u), float(v)) for c, u, v in data.get("map_labels", [])),
            map_agent=tuple(data["map_agent"]) if data.get("map_agent") else None,
        )


def _px(u: float, v: float) -> tuple[float, float]:
    """A pixel rounded to 1/100 (so that a stored copy reads back bit for bit)."""
    return round(float(u), 2), round(float(v), 2)


def image_size(image: np.ndarray | None) -> tuple[int, int] | None:
    """(width, height) of an image, or None."""
    return None if image is None else (int(image.shape[1]), int(image.shape[0]))


def _shown_scale(rendered: RenderedMap, map_size: tuple[int, int]) -> np.ndarray:
    full_h, full_w = rendered.image.shape[:2]
    return np.array([map_size[0] / full_w, map_size[1] / full_h])


def shown_map_pixel(rendered: RenderedMap, map_size: tuple[int, int]) -> Callable[[float, float], tuple[float, float]]:
    """World (x, y) -> pixel (u, v) on the map image as shown at ``map_size`` (width, height),
    rounded as every stored pixel is; points outside the image map outside it."""
    scale = _shown_scale(rendered, map_size)
    affine = np.asarray(rendered.world_to_pixel, dtype=float)

    def to_map(x: float, y: float) -> tuple[float, float]:
        u, v = (affine[:2, :2] @ np.array([x, y]) + affine[:2, 2]) * scale
        return _px(u, v)

    return to_map


def prompt_points(
    planner_input: PlannerInput, view_image: np.ndarray | None, map_image: np.ndarray | None
) -> PromptPoints:
    """The pixels of markers, labels and agent in the shown ``view_image`` and ``map_image``.

    ``view_image`` / ``map_image`` are the images the prompt shows (after downscaling), or None
    when the prompt shows none; markers are only placed on a view that is the prompted one."""
    view_size, map_size = image_size(view_image), image_size(map_image)
    view_markers: dict[int, tuple[float, float]] = {}
    if view_size and planner_input.prompted_view is not None and planner_input.markers:
        full_h, full_w = planner_input.prompted_view.shape[:2]
        sx, sy = view_size[0] / full_w, view_size[1] / full_h
        view_markers = {i: _px(m.pixel[0] * sx, m.pixel[1] * sy) for i, m in planner_input.markers.items()}
    map_markers: dict[int, tuple[float, float]] = {}
    labels: tuple[tuple[str, float, float], ...] = ()
    agent = None
    rendered = planner_input.rendered_map
    if map_size and rendered is not None:
        scale = _shown_scale(rendered, map_size)
        to_map = shown_map_pixel(rendered, map_size)
        map_markers = {i: to_map(m.world[0], m.world[1]) for i, m in planner_input.markers.items()}
        labels = tuple((lab.category, *_px(*(np.asarray(lab.anchor_pixel, dtype=float) * scale))) for lab in rendered.labels)
        pose = planner_input.observation.pose
        agent = to_map(pose.x, pose.y)
    return PromptPoints(view_size, map_size, view_markers, map_markers, labels, agent)
