"""The recorder writes one picture per decision and an episode video, and nothing when off."""

from __future__ import annotations

import json

import cv2
import numpy as np

from step_framework.runner import run_file
from step_framework.types import Decision, EpisodeSpec, Observation, PlannerInput, PlannerReply, Pose2D, RenderedMap
from step_plugins.recorder.recorder import PANEL_HEIGHT, compose


def _results(run_dir):
    return [json.loads(line) for line in (run_dir / "results.jsonl").read_text().splitlines()]


def test_recording_writes_frames_and_a_video(toy_recipe, tmp_path):
    path = toy_recipe(env_params="{episodes: 2}", run="record: true")
    run_file(path, show_progress=False)
    run_dir = tmp_path / "runs" / "toy"
    results = _results(run_dir)
    assert len(results) == 2
    for result in results:
        folder = run_dir / "episodes" / result["episode_id"]
        frames = sorted(folder.glob("decision_*.png"))
        assert len(frames) == result["planner_calls"] > 0
        assert result["extra"]["recording"]["frames"] == len(frames)
        image = cv2.imread(str(frames[0]))
        assert image.shape[0] == PANEL_HEIGHT and image.shape[1] > 2 * PANEL_HEIGHT
        video = folder / result["extra"]["recording"]["video"]
        capture = cv2.VideoCapture(str(video))
        count = 0
        while capture.read()[0]:
            count += 1
        assert count == len(frames)


def test_no_recording_by_default(toy_recipe, tmp_path):
    path = toy_recipe(env_params="{episodes: 1}")
    run_file(path, show_progress=False)
    run_dir = tmp_path / "runs" / "toy"
    assert not list(run_dir.glob("episodes/*/decision_*.png"))
    assert "recording" not in _results(run_dir)[0]["extra"]


def test_frame_shows_view_map_and_reasoning():
    rgb = np.zeros((120, 160, 3), np.uint8)
    rgb[:, :, 0] = 255  # a red view
    observation = Observation(rgb, np.ones((120, 160), np.float32), np.eye(3), np.eye(4), Pose2D(0, 0, 0))
    rendered = RenderedMap(np.full((200, 200, 3), (0, 0, 255), np.uint8), [], np.eye(3))
    planner_input = PlannerInput("Find a mug.", observation, EpisodeSpec("e", "objectnav", "Find a mug."),
                                 rendered_map=rendered)
    frame = compose(planner_input, PlannerReply(Decision("marker", marker_id=4), reasoning="Mug is ahead-left."), 0)
    view_w = round(160 * PANEL_HEIGHT / 120)
    assert frame.shape == (PANEL_HEIGHT, view_w + PANEL_HEIGHT + 480, 3)
    assert frame[PANEL_HEIGHT // 2, view_w // 2].tolist() == [255, 0, 0]  # view panel, RGB
    assert frame[PANEL_HEIGHT // 2, view_w + PANEL_HEIGHT // 2].tolist() == [0, 0, 255]  # map panel
    text = frame[:, view_w + PANEL_HEIGHT :]
    assert (text > 200).any()  # some text was drawn
