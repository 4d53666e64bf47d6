"""Per-decision pictures, a decision log and an episode video of what the agent saw, thought and chose.

Each decision becomes one frame: the prompted view with its markers | the Annotated Semantic
Map | the reasoning text and the decision. Frames are written as ``decision_<nnn>.png`` in the
episode's folder and appended to ``episode.mp4`` as they come (nothing is kept in memory);
when the MP4 encoder is unavailable, frames are kept small and written as ``episode.gif``.
The view and the map are also written on their own (``view_<nnn>.png``, ``map_<nnn>.png``) and
each decision gets a line in ``decisions.jsonl`` (:func:`.decisions.decision_line`), which is
what ``step-view`` shows.
"""

from __future__ import annotations

import json
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from step_framework.disk import stop_when_full, write_png
from step_framework.run_folder import DECISIONS_FILE
from step_framework.types import PlannerInput, PlannerReply

from .decisions import decision_line

PANEL_HEIGHT = 360
TEXT_WIDTH = 480
FPS = 2.0
FONT = cv2.FONT_HERSHEY_SIMPLEX
BACKGROUND = (24, 24, 24)


def _fit(image: np.ndarray | None, height: int, title: str) -> np.ndarray:
    """``image`` (RGB) scaled to ``height`` rows, with a title; a grey placeholder if None."""
    if image is None:
        panel = np.full((height, height, 3), 60, np.uint8)
        cv2.putText(panel, f"no {title}", (12, height // 2), FONT, 0.6, (200, 200, 200), 1, cv2.LINE_AA)
        return panel
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    img = img[:, :, :3].astype(np.uint8)
    width = max(1, int(round(img.shape[1] * height / img.shape[0])))
    panel = cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA)
    cv2.rectangle(panel, (0, 0), (min(width, 10 + 9 * len(title)), 20), (0, 0, 0), -1)
    cv2.putText(panel, title, (4, 15), FONT, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return panel


def _text_panel(lines: list[str], height: int, width: int) -> np.ndarray:
    panel = np.full((height, width, 3), BACKGROUND, np.uint8)
    y = 20
    for line in lines:
        bold = line.startswith("Decision:")
        for piece in textwrap.wrap(line, width=width // 8) or [""]:
            if y > height - 8:
                return panel
            colour = (120, 230, 120) if bold else (235, 235, 235)
            cv2.putText(panel, piece, (8, y), FONT, 0.42, colour, 1, cv2.LINE_AA)
            y += 17
        y += 4
    return panel


def compose(planner_input: PlannerInput, reply: PlannerReply, index: int) -> np.ndarray:
    """One RGB frame: view with markers | semantic map | reasoning and decision."""
    view = planner_input.prompted_view if planner_input.prompted_view is not None else planner_input.observation.rgb
    rendered = planner_input.rendered_map.image if planner_input.rendered_map is not None else None
    subgoal = planner_input.subgoal
    header = [
        f"#{index}  step {planner_input.step}",
        f"Instruction: {planner_input.instruction}",
        f"Subgoal: {subgoal.action} {subgoal.target or ''} {subgoal.receptacle or ''}".rstrip()
        if subgoal
        else "Subgoal: (none)",
    ]
    if planner_input.feedback:
        header.append(f"Feedback: {planner_input.feedback}")
    lines = header + [f"Reasoning: {reply.reasoning or reply.raw_text or '-'}", f"Decision: {reply.decision.describe()}"]
    panels = [
        _fit(view, PANEL_HEIGHT, "view + markers" if planner_input.prompted_view is not None else "view"),
        _fit(rendered, PANEL_HEIGHT, "semantic map"),
        _text_panel(lines, PANEL_HEIGHT, TEXT_WIDTH),
    ]
    return np.concatenate(panels, axis=1)


def _write_rgb(path: Path, image: np.ndarray) -> None:
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    write_png(path, cv2.cvtColor(np.ascontiguousarray(img[:, :, :3].astype(np.uint8)), cv2.COLOR_RGB2BGR))


@dataclass
class EpisodeRecording:
    """Frames and decision lines of one episode, written to ``folder`` as they arrive."""

    folder: Path
    writer: cv2.VideoWriter | None = None
    size: tuple[int, int] | None = None  # (width, height) of the video
    gif_frames: list[np.ndarray] = field(default_factory=list)
    frames: int = 0

    def __post_init__(self) -> None:
        self.log = open(self.folder / DECISIONS_FILE, "w", encoding="utf-8")  # a rerun starts it afresh

    def add_decision(self, planner_input: PlannerInput, reply: PlannerReply) -> None:
        """Write decision ``self.frames``: its view, its map, its log line and its composite frame."""
        index = self.frames
        files = {"frame": f"decision_{index:03d}.png"}
        view = planner_input.prompted_view if planner_input.prompted_view is not None else planner_input.observation.rgb
        if view is not None:
            files["view"] = f"view_{index:03d}.png"
            _write_rgb(self.folder / files["view"], view)
        if planner_input.rendered_map is not None:
            files["map"] = f"map_{index:03d}.png"
            _write_rgb(self.folder / files["map"], planner_input.rendered_map.image)
        text = json.dumps(decision_line(planner_input, reply, index, files)) + "\n"
        with stop_when_full(self.folder / DECISIONS_FILE, len(text.encode("utf-8"))):
            self.log.write(text)
            self.log.flush()
        self.add(compose(planner_input, reply, index))

    def add(self, frame_rgb: np.ndarray) -> None:
        bgr = cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2BGR)
        write_png(self.folder / f"decision_{self.frames:03d}.png", bgr)
        self.frames += 1
        if self.size is None:
            h, w = bgr.shape[:2]
            self.size = (w - w % 2, h - h % 2)
            writer = cv2.VideoWriter(str(self.folder / "episode.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), FPS, self.size)
            self.writer = writer if writer.isOpened() else None
        frame = cv2.resize(bgr, self.size) if bgr.shape[1::-1] != self.size else bgr
        if self.writer is not None:
            self.writer.write(frame)
        else:
            self.gif_frames.append(cv2.resize(frame, (self.size[0] // 2, self.size[1] // 2)))

    def close(self) -> Path | None:
        """Finish the log and the video; returns the video's path (None when there were no frames)."""
        with stop_when_full(self.folder / DECISIONS_FILE, 0):
            self.log.close()
        if self.writer is not None:
            self.writer.release()
            video = self.folder / "episode.mp4"
            if not video.is_file() or video.stat().st_size == 0:  # the encoder reports nothing itself
                raise OSError(f"cannot write the episode video {video}")
            return video
        if self.gif_frames:
            path = self.folder / "episode.gif"
            animation = cv2.Animation(frames=self.gif_frames, durations=[int(1000 / FPS)] * len(self.gif_frames))
            if not cv2.imwriteanimation(str(path), animation):
                raise OSError(f"cannot write the episode video {path}")
            return path
        return None
