"""What the qwen_vl / openai planner is shown at one decision step, as one PNG.

Renders the analytic kitchen (step_plugins.perception.synthetic), runs the default perception
stages (gt, som, voxel, asm) over a few turns, builds the planner prompt with the chosen
ablation switches and draws its images (prompted view, Annotated Semantic Map) beside the
system and user text.

    .venv/bin/python scripts/show_vlm_prompt.py [--out vlm_prompt.png] [--no-markers] [--no-map] [--no-cot]
"""

from __future__ import annotations

import argparse
import textwrap

import cv2
import numpy as np

from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import EpisodeSpec, PlannerInput, Pose2D, Subgoal
from step_plugins.perception import synthetic
from step_plugins.vlm.params import PromptParams
from step_plugins.vlm.prompts import build_prompt


class _Kitchen:
    def categories(self) -> tuple[str, ...]:
        return synthetic.KITCHEN_CATEGORIES


def _text_panel(text: str, width: int, height: int) -> np.ndarray:
    panel = np.full((height, width, 3), 255, np.uint8)
    y = 16
    for paragraph in text.splitlines():
        for line in textwrap.wrap(paragraph, 95) or [""]:
            cv2.putText(panel, line, (8, y), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (20, 20, 20), 1, cv2.LINE_AA)
            y += 16
            if y > height - 8:
                return panel
    return panel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="vlm_prompt.png")
    parser.add_argument("--no-markers", action="store_true")
    parser.add_argument("--no-map", action="store_true")
    parser.add_argument("--no-cot", action="store_true")
    args = parser.parse_args()
    plugins = load_plugins()
    context = BuildContext(seed=0, stages={"environment": _Kitchen()})

    def build(kind: str, name: str):
        spec = plugins.stages.get(kind, name)
        context.stages[kind] = spec.build(spec.params(), context)
        return context.stages[kind]

    segmenter, prompter = build("segmenter", "gt"), build("marker_prompter", "som")
    mapper, renderer = build("mapper", "voxel"), build("map_renderer", "asm")
    episode = EpisodeSpec("show", "pick_and_place_simple", "Put the apple in the fridge.",
                          (Subgoal("navigate", "Apple"), Subgoal("pickup", "Apple")))
    mapper.reset(episode)
    scene = synthetic.kitchen()
    for pose in synthetic.turn_poses(-1.5, -1.5, steps=4, start_deg=90.0):  # look around, end facing +x
        observation = synthetic.render(scene, pose, pitch_down_deg=30.0)
        segmentation = segmenter.segment(observation)
        semantic_map = mapper.update(observation, segmentation)
    markers = prompter.prompt(observation, segmentation)
    planner_input = PlannerInput(
        instruction=episode.instruction, observation=observation, episode=episode,
        subgoal=episode.subgoals[0], subgoals=episode.subgoals, prompted_view=markers.image,
        markers=markers.markers, semantic_map=semantic_map,
        rendered_map=renderer.render(semantic_map, focus=["Apple"]), segmentation=segmentation,
    )
    params = PromptParams(use_markers=not args.no_markers, use_map=not args.no_map, use_cot=not args.no_cot)
    prompt = build_prompt(planner_input, params)
    images = prompt.images()
    side = 360
    tiles = [cv2.resize(im, (side * im.shape[1] // im.shape[0], side)) for im in images] or [
        np.full((side, side, 3), 255, np.uint8)]
    strip = np.concatenate(tiles, axis=1)
    text = prompt.text()
    panel = _text_panel(text, max(strip.shape[1], 760), 16 * (len(text.splitlines()) + 14))
    strip = np.pad(strip, ((0, 0), (0, panel.shape[1] - strip.shape[1]), (0, 0)), constant_values=255)
    cv2.imwrite(args.out, cv2.cvtColor(np.concatenate([strip, panel], axis=0), cv2.COLOR_RGB2BGR))
    print(f"{args.out}: {len(images)} image(s), {len(markers.markers)} markers, {len(text)} characters of text")


if __name__ == "__main__":
    main()
