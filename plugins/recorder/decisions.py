"""One line of ``decisions.jsonl``: what the planner saw and chose at one decision, as plain JSON.

The viewer (``step-view``) reads these lines; images are referenced by file name, relative to
the episode's folder. Pixel coordinates are ``[u, v]`` = (column, row) of the named image.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from step_framework.types import Episode, EpisodeSpec, PlannerInput, PlannerReply

#: How far ahead of the agent (metres) ``heading_pixel`` lies on the map.
HEADING_ARROW_M = 0.5


def _pixel(world_to_pixel: np.ndarray, x: float, y: float) -> list[float]:
    u, v, w = np.asarray(world_to_pixel, dtype=float) @ (x, y, 1.0)
    return [round(float(u / w), 2), round(float(v / w), 2)]


def subgoal_text(planner_input: PlannerInput) -> str:
    subgoal = planner_input.subgoal
    if subgoal is None:
        return ""
    return subgoal.text or " ".join(p for p in (subgoal.action, subgoal.target, subgoal.receptacle) if p)


def decision_line(planner_input: PlannerInput, reply: PlannerReply, index: int, files: dict[str, str]) -> dict[str, Any]:
    """The JSON record of decision ``index``; ``files`` names its images (view, map, frame)."""
    observation = planner_input.observation
    pose = observation.pose
    rendered = planner_input.rendered_map
    map_pose = None
    if rendered is not None:
        h = math.radians(pose.heading_deg)
        map_pose = {
            "pixel": _pixel(rendered.world_to_pixel, pose.x, pose.y),
            "heading_pixel": _pixel(
                rendered.world_to_pixel, pose.x + HEADING_ARROW_M * math.cos(h), pose.y + HEADING_ARROW_M * math.sin(h)
            ),
            "world_to_pixel": np.round(np.asarray(rendered.world_to_pixel, dtype=float), 6).tolist(),
        }
    subgoal = planner_input.subgoal
    return {
        "index": index,
        "step": planner_input.step,
        "subgoal": subgoal_text(planner_input),
        "subgoal_record": subgoal.to_dict() if subgoal is not None else None,
        "subgoal_index": planner_input.subgoal_index,
        "subgoals": len(planner_input.subgoals),
        "reasoning": reply.reasoning,
        "raw_text": reply.raw_text if reply.raw_text != reply.reasoning else "",
        "decision": reply.decision.describe(),
        "decision_record": reply.decision.to_dict(),
        "parse_failed": reply.parse_failed,
        "feedback": planner_input.feedback,
        "failure": planner_input.failure.value if planner_input.failure is not None else None,
        "pose": {"x": round(pose.x, 4), "y": round(pose.y, 4), "heading_deg": round(pose.heading_deg, 2)},
        "map_pose": map_pose,
        "held_object": observation.held_object,
        "camera_pitch_deg": round(float(observation.camera_pitch_deg), 2),
        "prompted": planner_input.prompted_view is not None,
        "markers": [
            [int(m.marker_id), round(float(m.pixel[0]), 1), round(float(m.pixel[1]), 1)]
            for m in planner_input.markers.values()
        ],
        "tokens_in": reply.tokens_in,
        "tokens_out": reply.tokens_out,
        "latency_ms": None if reply.latency_ms is None else round(reply.latency_ms, 3),
        "images": files,
    }


def episode_header(episode: EpisodeSpec | Episode) -> dict[str, Any]:
    """``episode.json``: the episode as a person reads it (no ground truth beyond the task type)."""
    public = episode.public() if isinstance(episode, EpisodeSpec) else episode
    return {
        "episode_id": public.episode_id,
        "instruction": public.instruction,
        "step_instructions": list(public.step_instructions),
        "scene_id": public.scene_id,
        "task_type": getattr(episode, "task_type", None),
    }
