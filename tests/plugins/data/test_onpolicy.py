"""On-policy rounds (DAgger) end to end on the real simulator: who drives, every visited state
labelled by the teacher, failed decisions as keyframes, the round folders and their aggregate,
a killed round resumed with nothing lost or repeated, and the recipe's mistakes.

The learner is a toy that fumbles (tests/toy/fumbling_learner.py: it tries the next interaction
from afar), so failures happen; one test seats STEP-lite itself. Three short episodes of a small
custom split; SAPIEN renders on the CPU, nothing is mocked.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from step_framework.types import FailureCode
from step_plugins.data import collect
from step_plugins.data.records import read_manifest, read_samples, shard_paths
from step_plugins.vlm.params import PromptParams
from step_plugins.vlm.prompts import build_prompt

ROOT = Path(__file__).resolve().parents[3]
RECIPE = ROOT / "recipes" / "data" / "dagger.yaml"
FUMBLER = ROOT / "tests" / "toy" / "fumbling_learner.py"
SMALL = [  # three short episodes of other task types than test_engine's
    "environment.params.split=custom",
    "environment.params.episodes=3",
    "environment.params.seed_start=5151",
    "environment.params.task_types=[pick_cool_then_place_in_recep, objectnav, pick_and_place_with_movable_recep]",
    "environment.params.rooms_max=2",
    "run.max_steps=100",
    "data.onpolicy.beta={values: [1.0, 0.5]}",  # round 1: the teacher acts at half the decisions
    "data.onpolicy.mix=step",
]
FUMBLING = ["planner.type=fumbler", f"-p{FUMBLER}"]


@pytest.fixture(scope="module")
def round_data(step_data):
    """``round_data(*args)``: step-data on the small split with the round's settings and ``args``."""
    return lambda *args: step_data(RECIPE, [*SMALL, "-q", *args])


@pytest.fixture(scope="module")
def made(tmp_path_factory, cache, round_data):
    """One round in this process: its folder of rounds, and (live planner input, keyframe) per decision."""
    rounds = tmp_path_factory.mktemp("dagger") / "d"
    seen = []
    original = collect.DataCollector._visited_keyframe

    def keep(self, planner_input, episode, observation):
        keyframe = original(self, planner_input, episode, observation)
        seen.append((planner_input, keyframe))
        return keyframe

    mp = pytest.MonkeyPatch()
    mp.setattr(collect.DataCollector, "_visited_keyframe", keep)
    try:
        code, out, err = round_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={rounds}",
                                    "run.workers=1", *FUMBLING)
    finally:
        mp.undo()
    assert code == 0, err
    return rounds, seen, out


def _stream_a(folder: Path):
    return [s for s in read_samples(folder) if s.stream == "A"]


def test_every_decision_is_a_labelled_keyframe_and_both_drivers_act(made):
    rounds, seen, out = made
    round_dir = rounds / "round-01"
    results = [json.loads(line) for line in (round_dir / "results.jsonl").read_text().splitlines()]
    counts = read_manifest(round_dir)["onpolicy"]
    assert counts["decisions"] == sum(r["planner_calls"] for r in results) == len(seen)
    no_label = sum(v for k, v in counts.items() if k.startswith("no_label/"))
    samples = _stream_a(round_dir)
    assert len(samples) + no_label + counts.get("same_state_repeats", 0) == counts["decisions"]
    assert counts["driver/learner"] > 0 and counts["driver/teacher"] > 0 and counts["reached_by_learner"] > 0
    assert {s.meta["driver"] for s in samples} == {"learner", "teacher"}
    assert {s.meta["label_source"] for s in samples} == {"expert", "explorer"}
    assert all(s.meta["round"] == 1 and s.episode_id == f"{s.meta['split_episode_id']}@r1" for s in samples)
    assert "on-policy decisions" in out


def test_a_target_the_planner_cannot_know_is_never_labelled_by_the_expert(made):
    rounds, _, _ = made
    unknown = [s for s in _stream_a(rounds / "round-01") if s.meta["facts"]["target"] and not s.meta["facts"]["known"]]
    assert unknown and all(s.meta["label_source"] == "explorer" for s in unknown)


def test_a_failed_decision_is_a_keyframe_with_its_code_labelled_by_the_teacher(made):
    rounds, _, _ = made
    failed = [s for s in _stream_a(rounds / "round-01") if s.meta["failure"] is not None]
    assert len(failed) >= 3
    codes = {code.value for code in FailureCode}
    for sample in failed:
        assert sample.meta["failure"] in codes
        assert "Feedback on the last action:" in sample.turn("user")
    # the fumbler's failures are interactions out of reach: the label walks closer instead
    assert any(s.history()[-1].kind == "interaction" and s.label["kind"] in ("marker", "base_action") for s in failed)


def test_each_sample_records_how_every_decision_of_its_history_went(made):
    """The outcomes a planner learns call by call (``DecisionOutcomes``), stored with the sample:
    the last one is the sample's own failure, and a failure stays in the record while its
    decision is in the history, as the learner saw it at inference."""
    rounds, _, _ = made
    samples = _stream_a(rounds / "round-01")
    for sample in samples:
        outcomes = sample.meta["history_outcomes"]
        assert len(outcomes) == len(sample.history())
        if outcomes:
            assert outcomes[-1] == sample.meta["failure"]
    assert any(code is not None for s in samples for code in s.meta["history_outcomes"][:-1])


def test_a_sample_is_exactly_the_prompt_the_learner_was_given(made):
    """A visited state's user turn and images are those of the planner input the loop gave the
    learner there: the same Stream A sample as an expert round's, at the learner's states."""
    rounds, seen, _ = made
    round_dir = rounds / "round-01"
    by_id = {s.id: s for s in _stream_a(round_dir)}
    checked = 0
    for planner_input, keyframe in seen[::5]:
        sample = by_id.get(f"{keyframe.key()}/action")
        if sample is None:
            continue
        live = build_prompt(planner_input, PromptParams())
        text = next(p["text"] for p in live.messages[1]["content"] if p["type"] == "text")
        assert sample.turn("user").endswith(text) and sample.turn("system") == live.messages[0]["content"][0]["text"]
        with Image.open(round_dir / sample.image("view")) as image:
            assert np.array_equal(np.asarray(image.convert("RGB")), live.view_image[..., :3])
        checked += 1
    assert checked >= 5


def test_the_folder_of_rounds_holds_their_aggregate(made):
    rounds, _, _ = made
    manifest = read_manifest(rounds)
    assert [r["folder"] for r in manifest["rounds"]] == ["round-01"] and manifest["rounds"][0]["onpolicy"]
    aggregated = list(read_samples(rounds))
    own = list(read_samples(rounds / "round-01"))
    assert sorted(s.id for s in aggregated) == sorted(s.id for s in own)
    assert len({s.id for s in aggregated}) == len(aggregated)
    assert all((rounds / image).is_file() and image.startswith("round-01/") for s in aggregated for image in s.images)
    assert manifest["onpolicy"] == read_manifest(rounds / "round-01")["onpolicy"]


def test_a_killed_round_resumed_loses_and_repeats_nothing(made, cache, tmp_path, round_data, kill_after_first_result):
    rounds, _, _ = made
    other = tmp_path / "again"
    results = other / "round-01" / "results.jsonl"
    args = [*SMALL, *FUMBLING, "-q", f"environment.params.episodes_dir={cache}", f"run.out_dir={other}", "run.workers=2"]
    done_before = kill_after_first_result(RECIPE, args, results)
    assert done_before < 3, "the round ended before it could be killed"
    code, _, err = round_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={other}", "run.workers=2",
                              *FUMBLING, "--resume")
    assert code == 0, err
    assert len(results.read_text().splitlines()) == 3
    for folder in ("round-01", "."):
        mine, theirs = shard_paths(rounds / folder), shard_paths(other / folder)
        assert [p.name for p in mine] == [p.name for p in theirs]
        for a, b in zip(mine, theirs):
            assert a.read_bytes() == b.read_bytes(), (folder, a.name)
    ids = [s.id for s in read_samples(other)]
    assert len(ids) == len(set(ids)) == sum(read_manifest(other)["samples"].values())


def test_step_lite_drives_a_round_as_the_learner(cache, tmp_path, round_data):
    code, out, err = round_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={tmp_path / 'lite'}",
                                "run.workers=1", "run.episodes=1", "run.max_steps=60", "data.skills=[]",
                                "data.onpolicy.beta={values: [1.0, 0.0]}")
    assert code == 0, err
    samples = _stream_a(tmp_path / "lite" / "round-01")
    assert samples and {s.meta["driver"] for s in samples} == {"learner"}


def test_visit_counts_are_the_earlier_decisions_near_each_place_and_a_replay_never_counts_more(made):
    """``meta.visits`` counts, of the episode's earlier decisions (every one the loop asked for,
    whoever acted), those within VISIT_RADIUS_M of the agent and of each marker. A replay from the
    samples (for rounds made before it was stored) misses the decisions without a kept sample
    and so never counts more."""
    from step_plugins.data.visits import VISIT_RADIUS_M, Visits
    from step_plugins.lite.dataset import replayed_visits, window_of

    rounds, seen, _ = made
    round_dir = rounds / "round-01"
    stored = {s.keyframe(): Visits.from_dict(s.meta["visits"]) for s in _stream_a(round_dir)}
    earlier: dict[str, list[tuple[float, float]]] = {}
    checked = 0
    for planner_input, keyframe in seen:
        mine = earlier.setdefault(keyframe.trajectory_id, [])
        pose = planner_input.observation.pose
        visits = stored.get((keyframe.trajectory_id, keyframe.step, keyframe.subgoal_index))
        if visits is not None and visits.here == sum(math.dist(p, (pose.x, pose.y)) <= VISIT_RADIUS_M for p in mine):
            checked += 1
        mine.append((pose.x, pose.y))
    assert checked >= 0.8 * len(stored)  # a state decided twice (same step) keeps its last visit's counts
    assert any(v.here >= 2 for v in stored.values())
    stream_a = sorted(_stream_a(round_dir), key=lambda s: (s.episode_id, s.step, s.subgoal_index))
    replayed = replayed_visits(stream_a, window_of(round_dir))
    assert replayed.keys() == stored.keys()
    assert all(replayed[k].here <= v.here for k, v in stored.items())
    assert sum(replayed[k] == v for k, v in stored.items()) >= 0.5 * len(stored)


def test_a_round_on_a_parsers_subgoals_labels_the_subgoals_the_learner_was_given(cache, tmp_path, round_data):
    """With the rules decomposer the learner works from the instruction's subgoals, not the
    episode's own: each sample is for the parsed subgoal it was taken for, and the expert still
    labels the states whose target the planner knows (the environment aligns the two)."""
    from step_plugins.planning.decomposers import RulesDecomposer
    from step_plugins.planning.language import Lexicon
    from step_plugins.planning.params import RulesParams
    from step_plugins.sapien_env.environment import SapienEnvironment
    from step_plugins.sapien_env.params import SapienEnvParams

    code, _, err = round_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={tmp_path / 'rules'}",
                              "run.workers=1", "run.episodes=2", "data.skills=[]", "task_decomposer={type: rules}",
                              *FUMBLING)
    assert code == 0, err
    settings = dict(a.split("=", 1) for a in SMALL[:5])
    env = SapienEnvironment(SapienEnvParams(
        split="custom", episodes=2, seed_start=5151, rooms_max=2, episodes_dir=str(cache),
        task_types=settings["environment.params.task_types"].strip("[]").split(", ")))
    parser = RulesDecomposer(RulesParams(), Lexicon(env.vocabulary()))
    def steps(subgoals):
        return [{"action": s.action, "target": s.target, "receptacle": s.receptacle} for s in subgoals]

    parsed = {e.episode_id: steps(parser.decompose(e.public())) for e in env.episodes()}
    own = {e.episode_id: steps(e.subgoals) for e in env.episodes()}
    samples = _stream_a(tmp_path / "rules" / "round-01")
    assert samples and any(parsed[e] != own[e] for e in parsed)
    for s in samples:
        assert s.meta["subgoal_spec"] == parsed[s.meta["split_episode_id"]][s.subgoal_index]
    assert {s.meta["label_source"] for s in samples} == {"expert", "explorer"}


def test_with_label_navigate_the_search_teachers_walks_are_labels_and_without_they_make_no_sample(cache, tmp_path,
                                                                                                 round_data):
    walks = ["run.workers=1", "run.episodes=2", "data.skills=[]", "task_decomposer={type: rules}",
             "data.onpolicy.explorer={type: heuristic, params: {navigate: true}}", *FUMBLING]
    for name, label in (("kept", "true"), ("dropped", "false")):
        code, _, err = round_data(f"environment.params.episodes_dir={cache}", f"run.out_dir={tmp_path / name}",
                                  f"data.onpolicy.label_navigate={label}", *walks)
        assert code == 0, err
        results = (tmp_path / name / "round-01" / "results.jsonl").read_text().splitlines()
        assert len(results) == 2 and all(json.loads(line)["error"] is None for line in results)
    kept, dropped = (_stream_a(tmp_path / name / "round-01") for name in ("kept", "dropped"))
    walked = [s for s in kept if s.label["kind"] == "navigate"]
    assert walked, "the search teacher walked to no mapped category in these episodes"
    assert all(s.meta["label_source"] == "explorer" and not s.meta["facts"]["known"] and s.label["target"]
               for s in walked)
    assert not any(s.label["kind"] == "navigate" for s in dropped)
    key = lambda s: (s.meta["split_episode_id"], s.step, s.subgoal_index)  # noqa: E731
    assert {key(s) for s in dropped} == {key(s) for s in kept} - {key(s) for s in walked}
