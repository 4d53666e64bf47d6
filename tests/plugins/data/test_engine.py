"""step-data end to end on the real simulator: the samples, their prompts, validation, the folder.

One small custom split (three short episodes) is distilled with the default recipe in this
process; a second run with two workers is killed after its first episode and resumed, and must
give byte-identical shards. No simulator mocks: SAPIEN renders on the CPU.
"""

from __future__ import annotations

import io
import json
import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from step_plugins.data import cli, collect
from step_plugins.data.records import IMAGE_TAG, read_manifest, read_samples, shard_paths, strip_image_tags
from step_plugins.vlm.chat import Completion
from step_plugins.vlm.params import GenerationParams
from step_plugins.vlm.parser import parse_decision
from step_plugins.vlm.planner import VLMPlanner

ROOT = Path(__file__).resolve().parents[3]
RECIPE = ROOT / "recipes" / "data" / "stepcot.yaml"
BROKEN = ROOT / "tests" / "toy" / "broken_teacher.py"
OBSERVER = ROOT / "tests" / "toy" / "observer_plugin.py"
SMALL = [
    "environment.params.split=custom",
    "environment.params.seed_start=4242",
    "environment.params.episodes=3",
    "environment.params.rooms_max=2",
    "environment.params.task_types=[objectnav, pick_and_place_simple, pick_heat_then_place_in_recep]",
    "run.max_steps=400",
]


def _step_data(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = cli.main([str(RECIPE), *SMALL, "-q", *args], out=out, err=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def hook_log(tmp_path_factory) -> Path:
    """Where the test observer plugin logs the life-cycle hooks of the ``made`` run."""
    return tmp_path_factory.mktemp("hooks") / "events.jsonl"


@pytest.fixture(scope="module")
def made(tmp_path_factory, cache, hook_log):
    """The dataset of one in-process run, and the keyframes its samples were made from."""
    folder = tmp_path_factory.mktemp("stepcot") / "d"
    captured = []
    original = collect.write_episode

    def keep(maker, episode, keyframes, *rest):
        captured.append((maker, list(keyframes)))
        return original(maker, episode, keyframes, *rest)

    mp = pytest.MonkeyPatch()
    mp.setattr(collect, "write_episode", keep)
    mp.setenv("STEP_TEST_OBSERVER_LOG", str(hook_log))
    try:
        code, out, err = _step_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={folder}", "run.workers=1",
                                    f"-p{OBSERVER}")
    finally:
        mp.undo()
    assert code == 0, err
    return folder, captured, out


class RecordingBackend:
    """A chat backend that keeps the prompts it is sent (the model is not the point here)."""

    def __init__(self) -> None:
        self.prompts = []

    def complete(self, prompt, generation, seed):
        self.prompts.append(prompt)
        return Completion("Decision: stop", 1, 1, 0.0)

    def close(self) -> None:
        pass


def test_streams_are_made_and_stream_a_passes_validation(made):
    folder, _, out = made
    manifest = read_manifest(folder)
    samples = list(read_samples(folder))
    assert manifest["samples"]["train"] + manifest["samples"]["heldout"] == len(samples)
    assert manifest["episodes"].get("heldout") == 1 and manifest["episodes"].get("train") == 2
    types = {s.type for s in samples}
    assert {"action", "pose", "direction", "semantic", "topology", "breakdown"} <= types
    made_a = manifest["candidates"]["A/action"]
    kept_a = sum(1 for s in samples if s.stream == "A")
    assert kept_a / made_a > 0.9, manifest["rejections"]
    labels = {s.label["kind"] for s in samples if s.stream == "A"}
    assert {"marker", "interaction", "stop"} <= labels, labels
    assert "Stream A validation" in out


def test_episodes_run_through_the_episode_loop_and_its_decisions_are_the_keyframes(made, hook_log):
    """The loop's life-cycle hooks see every decision and action of every episode, and with
    ``keyframes: every`` the keyframes sit exactly at the expert's acting decisions."""
    folder, captured, _ = made
    events = [json.loads(line) for line in hook_log.read_text().splitlines()]
    results = [json.loads(line) for line in (folder / "results.jsonl").read_text().splitlines()]
    assert len(results) == 3 and len(captured) == 3
    for result in results:
        mine = [e for e in events if e.get("episode") == result["episode_id"]]
        assert sum(e["event"] == "after_decision" for e in mine) == result["planner_calls"]
        assert sum(e["event"] == "after_action" for e in mine) == result["steps"] > 0
        assert result["extra"]["observed"] is True  # step_episode_end ran on this very result
    for _, keyframes in captured:
        episode_id = keyframes[0].episode.episode_id
        decided = [e for e in events if e["event"] == "after_decision" and e["episode"] == episode_id]
        acting = {e["step"] for e in decided if e["decision"] != "stop"}
        assert acting <= {k.step for k in keyframes} <= {e["step"] for e in decided}


def test_every_sample_has_one_tag_per_existing_image_and_a_consistent_answer(made):
    folder, _, _ = made
    for s in read_samples(folder):
        assert s.tag_count() == len(s.images), s.id
        _, leading = strip_image_tags(s.turn("user"))
        assert leading == len(s.images) and IMAGE_TAG not in s.turn("assistant"), s.id
        assert all((folder / image).is_file() for image in s.images), s.id
        if s.stream == "A":
            parsed = parse_decision(s.turn("assistant"), categories=[s.label.get("target") or "Apple"])
            assert not parsed.parse_failed and parsed.decision.kind == s.label["kind"], s.id


def test_a_stream_a_user_turn_is_exactly_what_the_qwen_vl_planner_sends(made):
    folder, captured, _ = made
    by_id = {s.id: s for s in read_samples(folder)}
    checked = 0
    for maker, keyframes in captured:
        for keyframe in keyframes[:: max(1, len(keyframes) // 4)]:
            sample = by_id.get(f"{keyframe.key()}/action")
            if sample is None:
                continue
            backend = RecordingBackend()
            VLMPlanner(backend, maker.config.prompt, GenerationParams()).decide(keyframe.planner_input)
            sent = backend.prompts[0]
            system = sent.messages[0]["content"][0]["text"]
            user_text = next(p["text"] for p in sent.messages[1]["content"] if p["type"] == "text")
            assert sample.turn("system") == system
            assert strip_image_tags(sample.turn("user")) == (user_text, len(sent.images()))
            for path, image in zip(sample.images, sent.images(), strict=True):
                saved = cv2.cvtColor(cv2.imread(str(folder / path)), cv2.COLOR_BGR2RGB)
                assert np.array_equal(saved, image), path
            checked += 1
    assert checked >= 4


def test_killed_then_resumed_with_two_workers_gives_byte_identical_shards(made, cache, tmp_path,
                                                                         kill_after_first_result):
    folder, _, _ = made
    other = tmp_path / "d2"
    args = [*SMALL, "-q", f"environment.params.episodes_dir={cache}", f"run.out_dir={other}", "run.workers=2"]
    done_before = kill_after_first_result(RECIPE, args, other / "results.jsonl")
    assert done_before < 3, "the run ended before it could be killed"
    code, _, err = _step_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={other}", "run.workers=2",
                              "--resume")
    assert code == 0, err
    assert len((other / "results.jsonl").read_text().splitlines()) == 3
    mine, theirs = shard_paths(folder), shard_paths(other)
    assert [p.name for p in mine] == [p.name for p in theirs]
    for a, b in zip(mine, theirs):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_a_teacher_that_names_the_wrong_marker_is_always_rejected(cache, tmp_path):
    code, _, err = _step_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={tmp_path / 'b'}",
                              "run.episodes=1", "run.workers=1", "data.skills=[]", f"-p{BROKEN}",
                              "data.teacher.type=wrong_marker")
    assert code == 0, err
    manifest = read_manifest(tmp_path / "b")
    markers = manifest["candidates"]["A/action"]
    assert markers > 0
    assert manifest["samples"] == {"train": 0, "heldout": 0}
    assert manifest["rejections"] == {"consistency": markers}


def test_step_lite_encodes_a_saved_sample_exactly_as_the_planner_encodes_the_live_input(made):
    """Train/inference parity: meta.points, the structured subgoal and the history the engine
    stores give STEP-lite the very arrays its planner computes at that moment."""
    from step_plugins.lite.dataset import encode_sample
    from step_plugins.lite.features import Categories
    from step_plugins.lite.planner import encode_input

    folder, captured, _ = made
    by_id = {s.id: s for s in read_samples(folder)}
    categories = Categories(["Apple", "Bowl", "CounterTop", "Fridge", "Microwave", "Sink"])
    checked = 0
    for maker, keyframes in captured:
        for keyframe in keyframes:
            sample = by_id.get(f"{keyframe.key()}/action")
            if sample is None:
                continue
            assert keyframe.sight is not None  # measured on the loop's view before the keyframe was made light
            live = encode_input(keyframe.planner_input, categories, maker.config.prompt, visited=keyframe.visited,
                                sight=keyframe.sight)
            stored = encode_sample(folder, sample, categories)
            for name, value in vars(live).items():
                assert np.array_equal(value, getattr(stored, name)), (sample.id, name)
            checked += 1
            markers = sample.meta["points"]["view_markers"]
            assert sorted(int(k) for k in markers) == sorted(keyframe.planner_input.markers)
    assert checked >= 10


def test_a_dataset_folder_another_process_writes_is_refused_before_anything_is_built(tmp_path, hold_folder):
    holder = hold_folder(tmp_path / "d")
    started = time.monotonic()
    code, _, err = _step_data(f"run.out_dir={tmp_path / 'd'}")
    assert code == 2 and f"holder pid {holder.pid}" in err and "Traceback" not in err, err
    assert time.monotonic() - started < 30  # no simulator was started
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == [".lock"]  # the holder's, nothing of ours


def test_visit_counts_are_stored_and_each_markers_floor_point_comes_back_from_its_map_pixel(made):
    """``meta.visits`` counts the trajectory's earlier decisions near each marker and here. For a
    dataset made before it was stored they are replayed (``replayed_visits``): each marker's floor
    point comes back from its pixel on the heading-up map, within a centimetre."""
    from step_plugins.data.visits import Visits
    from step_plugins.lite.dataset import marker_floor_points, window_of
    from step_plugins.vlm.pointing import PromptPoints

    folder, captured, _ = made
    by_id = {s.id: s for s in read_samples(folder)}
    window = window_of(folder)
    assert window
    checked = 0
    for maker, keyframes in captured:
        for keyframe in keyframes:
            sample = by_id.get(f"{keyframe.key()}/action")
            if sample is None or not keyframe.planner_input.markers:
                continue
            floor = marker_floor_points(PromptPoints.from_dict(sample.meta["points"]), tuple(sample.meta["pose"]), window)
            for marker_id, marker in keyframe.planner_input.markers.items():
                if marker_id in floor:
                    assert math.dist(floor[marker_id], marker.world[:2]) < 0.01, (sample.id, marker_id)
                    checked += 1
    assert checked >= 50
    stored = [Visits.from_dict(s.meta["visits"]) for s in by_id.values() if s.stream == "A"]
    assert any(v.here > 0 for v in stored) and any(any(v.markers.values()) for v in stored)


def test_every_action_sample_stores_what_the_view_showed_and_the_experts_interactions_are_in_reach(made):
    """``meta.sight`` is measured on the loop's view before the keyframe is made light: where the
    expert interacts, the object it acts on is in view and within the heuristic's reach."""
    from step_plugins.data.sight import Sight
    from step_plugins.planning.params import HeuristicParams

    folder, _, _ = made
    stream_a = [s for s in read_samples(folder) if s.stream == "A"]
    assert stream_a and all("sight" in s.meta for s in stream_a)
    acts = [s for s in stream_a if (s.label or {}).get("kind") == "interaction" and s.meta.get("label_source") != "explorer"]
    assert acts
    reach = HeuristicParams().reach_m
    for sample in acts:
        spec = sample.meta["subgoal_spec"]
        aimed = spec["receptacle"] if spec["action"] == "put" else spec["target"]
        seen = Sight.from_dict(sample.meta["sight"]).objects.get(sample.label.get("target") or aimed)
        assert seen is not None and seen.range_m is not None and seen.range_m <= reach + 0.1, (sample.id, seen)
