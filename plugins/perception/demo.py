"""A short perception run for the check scripts and docs: turn on the spot, perceive each view.

``run("synthetic")`` uses the analytic kitchen of :mod:`.synthetic` (no simulator),
``run("sapien_room")`` the same kitchen rendered by SAPIEN (:mod:`.sapien_room`), and
``run("sapien")`` (or any registered environment) builds that environment through the
plugin registry and turns in its first episode. Every stage is built with default params.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from step_framework.stages import BuildContext
from step_framework.types import Action, MarkerSet, Observation, Pose2D, RenderedMap, Segmentation, SemanticMap

from . import palette, synthetic
from .asm import AsmRenderer
from .gt import GtSegmenter
from .params import AsmParams, SomParams, VoxelParams
from .som import SomPrompter
from .voxel import VoxelMapper


@dataclass
class DemoResult:
    observation: Observation
    segmentation: Segmentation
    markers: MarkerSet
    semantic_map: SemanticMap
    rendered: RenderedMap
    focus: tuple[str, ...]


def run(environment: str = "synthetic", turns: int = 5, focus: tuple[str, ...] = ("Apple", "DiningTable")) -> DemoResult:
    """Perceive ``turns`` views 90° apart; the result shows the view with the most markers."""
    env = None
    if environment in ("synthetic", "sapien_room"):
        scene = synthetic.kitchen()
        vocabulary = synthetic.KITCHEN_VOCABULARY
        poses = synthetic.turn_poses(-1.6, -0.4, steps=4, start_deg=180.0) + [Pose2D(-1.6, -0.4, 10.0)]
        if environment == "synthetic":
            observations = [synthetic.render(scene, p) for p in poses[:turns]]
        else:
            from .sapien_room import SapienRoom

            room = SapienRoom(scene)
            observations = [room.render(p) for p in poses[:turns]]
            room.close()
    else:
        from step_framework.plugins import load_plugins

        spec = load_plugins().stages.get("environment", environment)
        env = spec.build(spec.params(), BuildContext(seed=0))
        episode = env.episodes()[0]
        vocabulary = env.vocabulary()
        observations = [env.reset(episode)]
        for _ in range(turns - 1):
            observations.append(env.step(Action("RotateLeft")))
    try:
        categories = vocabulary.categories
        segmenter = GtSegmenter(categories, vocabulary.traversable)
        mapper = VoxelMapper(VoxelParams(), categories, vocabulary.structural, vocabulary.traversable)
        prompter = SomPrompter(SomParams())
        best: tuple[int, Observation, Segmentation, MarkerSet] | None = None
        for obs in observations:
            seg = segmenter.segment(obs)
            semantic_map = mapper.update(obs, seg)
            markers = prompter.prompt(obs, seg)
            if best is None or len(markers.markers) > best[0]:
                best = (len(markers.markers), obs, seg, markers)
        assert best is not None
        present = tuple(f for f in focus if f in semantic_map.categories)
        rendered = AsmRenderer(AsmParams(), vocabulary.large).render(semantic_map, focus=present)
        # the view shown is the one with the most markers; the map has seen every view
        return DemoResult(best[1], best[2], best[3], semantic_map, rendered, present)
    finally:
        if env is not None:
            env.close()


def raw_map_image(semantic_map: SemanticMap, crop_m: float = 12.0) -> np.ndarray:
    """The raw map M_t as an RGB image (north up): obstacles dark, explored light, categories coloured."""
    m = semantic_map
    colours = palette.category_colours(len(m.categories))
    image = np.empty(m.grid.shape[1:] + (3,), dtype=np.uint8)
    image[:] = palette.UNEXPLORED
    image[m.explored > 0] = palette.FREE
    image[m.obstacle > 0] = palette.OBSTACLE
    for i in range(len(m.categories)):
        image[m.grid[2 + i] > 0] = colours[i]
    r, c = m.world_to_cell(m.agent_pose.x, m.agent_pose.y)
    half = int(crop_m / m.resolution / 2)
    image[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2] = palette.AGENT
    crop = image[max(r - half, 0):r + half, max(c - half, 0):c + half]
    return np.ascontiguousarray(crop[::-1])  # row = y grows upwards on screen
