"""The on-policy teacher does not cheat: while the subgoal's object is neither in view nor on
the map, no label depends on where it really is.

Two teacher-driven rounds (round 0: β = 1) run the same episodes, once as they are and once
with the first subgoal's object moved to another receptacle of the same layout, out of the first
view (tests/toy/moved_target.py). Until the object is known in either run, the two runs' labels
must be the same; once it is seen they differ (the expert's path is the label then). The same
comparison with a teacher that always asks the privileged expert, as an expert-only dataset is
labelled, finds different labels before anything was seen: the test can fail.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from step_plugins.data import labeller

ROOT = Path(__file__).resolve().parents[3]
RECIPE = ROOT / "recipes" / "data" / "dagger.yaml"
TOY = ROOT / "tests" / "toy"
EPISODES = [  # two pick-and-place episodes whose object is out of the first view, wherever it is
    "environment.params.split=custom",
    "environment.params.seed_start=7012",
    "environment.params.episodes=2",
    "environment.params.rooms_max=2",
    "environment.params.task_types=[pick_and_place_simple]",
    "run.max_steps=150",
    "run.workers=1",
    "data.onpolicy.round=0",
    "data.skills=[]",
    "planner.type=fumbler",
    f"-p{TOY / 'fumbling_learner.py'}",
    f"-p{TOY / 'moved_target.py'}",
    "-q",
]


def _labels(step_data, folder: Path, environment: str, cache: Path) -> dict[str, list[tuple]]:
    """Per episode, its Stream A keyframes in order: (step, subgoal, label, target known)."""
    code, _, err = step_data(RECIPE, [f"environment.type={environment}", *EPISODES, f"run.out_dir={folder}",
                                      f"environment.params.episodes_dir={cache}"])
    assert code == 0, err
    out: dict[str, list[tuple]] = {}
    for path in sorted((folder / "round-00" / "episodes").glob("*/samples.jsonl")):
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        out[path.parent.name] = [(s["step"], s["subgoal_index"], json.dumps(s["label"], sort_keys=True),
                                  s["meta"]["facts"]["known"]) for s in rows if s["stream"] == "A"]
    return out


def _compare(here: dict[str, list[tuple]], moved: dict[str, list[tuple]]) -> tuple[int, bool, bool]:
    """(keyframes before the object is known in either run, whether those labels are the same,
    whether any labels differ after it)."""
    assert here.keys() == moved.keys() and here
    before, same, differ_after = 0, True, False
    for episode in here:
        a, b = here[episode], moved[episode]
        unknown = 0
        while unknown < min(len(a), len(b)) and not a[unknown][3] and not b[unknown][3]:
            unknown += 1
        before += unknown
        same &= a[:unknown] == b[:unknown]
        differ_after |= a[unknown:] != b[unknown:]
    return before, same, differ_after


@pytest.fixture(scope="module")
def runs(tmp_path_factory, step_data, cache):
    root = tmp_path_factory.mktemp("moved")
    return {env: _labels(step_data, root / env, env, cache) for env in ("sapien", "sapien_moved")}


def test_labels_before_the_target_is_seen_do_not_depend_on_where_it_is(runs):
    before, same, differ_after = _compare(runs["sapien"], runs["sapien_moved"])
    assert before >= 3  # the search teacher labelled states in both runs
    assert same
    assert differ_after  # once seen, the expert's path to where it really is is the label


def test_a_teacher_that_asks_the_expert_everywhere_is_caught(step_data, cache, tmp_path, monkeypatch):
    def privileged(self, keyframe, seen):
        return self._expert(keyframe, self.environment.expert_advice(keyframe.subgoal_index))

    monkeypatch.setattr(labeller.Labeller, "label", privileged)
    here = _labels(step_data, tmp_path / "a", "sapien", cache)
    moved = _labels(step_data, tmp_path / "b", "sapien_moved", cache)
    before, same, _ = _compare(here, moved)
    assert before >= 1 and not same
