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


def test_recording_writes_a_decision_log_and_separate_images(toy_recipe, tmp_path):
    path = toy_recipe(env_params="{episodes: 1}", run="record: true")
    run_file(path, show_progress=False)
    run_dir = tmp_path / "runs" / "toy"
    result = _results(run_dir)[0]
    folder = run_dir / "episodes" / result["episode_id"]
    assert result["extra"]["recording"]["decisions"] == "decisions.jsonl"
    header = json.loads((folder / "episode.json").read_text())
    assert header["episode_id"] == result["episode_id"] and header["instruction"]
    lines = [json.loads(line) for line in (folder / "decisions.jsonl").read_text().splitlines()]
    assert len(lines) == result["planner_calls"]
    assert [line["index"] for line in lines] == list(range(len(lines)))
    steps = [line["step"] for line in lines]
    assert steps == sorted(steps)
    for line in lines:
        assert set(line["pose"]) == {"x", "y", "heading_deg"} and line["decision"]
        assert (folder / line["images"]["view"]).exists() and (folder / line["images"]["frame"]).exists()


def test_decision_line_puts_the_pose_on_the_map():
    from step_plugins.recorder.decisions import decision_line
    from step_framework.types import FailureCode, Subgoal

    observation = Observation(np.zeros((4, 4, 3), np.uint8), np.ones((4, 4), np.float32), np.eye(3), np.eye(4),
                              Pose2D(1.0, 2.0, 90.0))
    w2p = np.array([[10.0, 0, 5], [0, -10.0, 100], [0, 0, 1]])  # 10 px per metre, v grows southwards
    rendered = RenderedMap(np.zeros((120, 120, 3), np.uint8), [], w2p)
    planner_input = PlannerInput("Find a mug.", observation, EpisodeSpec("e", "objectnav", "Find a mug."),
                                 subgoal=Subgoal("navigate", "Mug"), rendered_map=rendered,
                                 failure=FailureCode.BLOCKED, feedback="blocked ahead", step=7)
    line = decision_line(planner_input, PlannerReply(Decision("stop"), reasoning="I see it."), 3, {"view": "v.png"})
    assert line["map_pose"]["pixel"] == [15.0, 80.0]
    assert line["map_pose"]["heading_pixel"] == [15.0, 75.0]  # heading 90° = +y = up on this map
    assert line["subgoal"] == "navigate Mug" and line["failure"] == "blocked" and line["feedback"] == "blocked ahead"
    assert line["decision"] == "stop" and line["reasoning"] == "I see it." and line["step"] == 7
    json.dumps(line)


def test_a_frame_that_cannot_be_written_stops_the_run_naming_it(toy_recipe, tmp_path, capsys, fill_disk):
    from step_framework.cli import main

    path = toy_recipe(env_params="{episodes: 3}", run="record: true")
    failed = fill_disk("view_002.png")  # the third decision of the first episode long enough
    assert main([str(path), "-q"]) == 2
    err = capsys.readouterr().err
    run_dir = tmp_path / "runs" / "toy"
    assert failed and failed[0].endswith("view_002.png")
    assert f"error: the disk is full: writing {failed[0]} needs" in err and "Traceback" not in err
    assert "libpng" not in err and "--resume" in err
    assert not [p for p in run_dir.rglob("*") if p.name.endswith(".tmp")]  # no temporary file left
    assert not (run_dir / "results.jsonl").exists()  # the first episode stopped, nothing else was written
    assert "no episode had finished" in err
    fill_disk("nothing", at=10**9)
    assert main([str(path), "-q", "--resume"]) == 0
    results = _results(run_dir)
    assert [r["episode_id"] for r in results] == ["grid-000", "grid-001", "grid-002"]
    for result in results:  # the rerun episode was recorded afresh, every frame
        frames = list((run_dir / "episodes" / result["episode_id"]).glob("view_*.png"))
        assert len(frames) == result["planner_calls"]
