"""The episode loop's shortcuts keep every trajectory: two valid_unseen episodes of recipes/heuristic.yaml
(the full pipeline with the hand-written planner, whose moves depend on no weights), and the same
two of recipes/full.yaml (the learned STEP-lite planner on the shipped weights).

Each episode is summed up by the loop's fingerprint of its decisions and moves
(``extra["trajectory"]``) and by a digest of what the planner was shown at each decision (the
prompted view, the rendered map and its labels). Both must equal the values the code had before
the stages were made cheap (issue 23), and the FMM local planner must give the same with its
distance-field reuse off, and with its narrow band off. A change that moves one step, or one pixel of a map, fails here; a
deliberate change of the simulator, the scenes or a stage's behaviour updates ``GOLDEN`` (and
says so in its commit).
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np
import pytest

from step_framework.fingerprint import EXTRA_KEY
from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.observer import EpisodeObserver
from step_framework.run_info import RunInfo
from step_framework.runner import SeededWorker, build_stages, close_stages, prepare
from step_framework.types import EpisodeSpec, PlannerInput, PlannerReply
from step_plugins.navigation.fmm import FmmLocalPlanner

ROOT = Path(__file__).resolve().parent.parent
EPISODES = ("valid_unseen-0000", "valid_unseen-0002")
#: (trajectory fingerprint, digest of the planner's images) per episode, from commit 9314b75.
GOLDEN = {
    "valid_unseen-0000": ("2bdc9681fb6a21285b3fa6f53c7fa8c2", "9853df40fb6fc878a5b1ac873fe4e109"),
    "valid_unseen-0002": ("522888b8b1566fff88568ccb1869a93b", "9924ed75bdca272eaabdae50098bc4dc"),
}

#: The same for recipes/full.yaml with the shipped dagger-s5 weights (2026-12-25). The trajectory
#: fingerprints are those of the committed run results/protocol/full-valid_unseen-24.
GOLDEN_LEARNED = {
    "valid_unseen-0000": ("287d9c137de6cbbfd6430fe9da58f9f2", "4615c49fe30326d6be3686b7690dcb04"),
    "valid_unseen-0002": ("bf38123f3574d08421625652962306f6", "c622fbd6da685a138eb02e7d64e734b0"),
}


class ShownDigest(EpisodeObserver):
    """A digest of the images and labels the planner was shown, decision by decision."""

    def __init__(self) -> None:
        self.digest = hashlib.blake2b(digest_size=16)

    def after_decision(self, episode: EpisodeSpec, planner_input: PlannerInput, reply: PlannerReply) -> None:
        rendered = planner_input.rendered_map
        for image in (planner_input.prompted_view, None if rendered is None else rendered.image):
            if image is not None:
                self.digest.update(np.ascontiguousarray(image).tobytes())
        if rendered is not None:
            self.digest.update(repr(rendered.labels).encode())


def trace(stages: Stages, hook, recipe, episodes: list[EpisodeSpec], out: Path) -> dict[str, tuple[str, str]]:
    """(trajectory fingerprint, shown digest) of each episode, run as ``step-run`` runs it."""
    limits = Limits(recipe.run.max_steps, recipe.run.max_failed_actions, recipe.run.max_local_steps)
    found = {}
    for episode in episodes:
        shown = ShownDigest()
        runner = EpisodeRunner(stages, hook, RunInfo(recipe, out), limits, shown)
        result = SeededWorker(recipe, runner).run_episode(episode)
        assert result.error is None, result.error
        found[episode.episode_id] = (result.extra[EXTRA_KEY], shown.digest.hexdigest())
    return found


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    plugins, loaded = prepare(ROOT / "recipes" / "heuristic.yaml")
    built = build_stages(loaded.recipe, plugins)
    episodes = [e for e in built.environment.episodes() if e.episode_id in EPISODES]
    yield built, plugins.hook, loaded.recipe, episodes, tmp_path_factory.mktemp("identity")
    close_stages(built)


def test_trajectories_and_planner_images_are_those_of_before(full):
    built, hook, recipe, episodes, out = full
    assert [e.episode_id for e in episodes] == list(EPISODES)
    assert trace(built, hook, recipe, episodes, out) == GOLDEN


@pytest.mark.parametrize("plain_setting", [{"reuse_field": False}, {"band_margin": 0.0}], ids=["no-reuse", "no-band"])
def test_fmm_field_reuse_and_narrow_band_change_no_move(full, plain_setting):
    built, hook, recipe, episodes, out = full
    local = built.local_planner
    assert isinstance(local, FmmLocalPlanner) and local.params.reuse_field and local.params.band_margin > 0
    plain = FmmLocalPlanner(local.params.model_copy(update=plain_setting), local.rotation_step_deg)
    found = trace(dataclasses.replace(built, local_planner=plain), hook, recipe, episodes[1:], out)
    assert found == {e.episode_id: GOLDEN[e.episode_id] for e in episodes[1:]}


def test_the_learned_pipeline_keeps_its_trajectories_and_planner_images(tmp_path):
    """A change that makes a stage cheap must not move the default method (the learned planner
    decides from the images, so a pixel that moves can change its moves)."""
    plugins, loaded = prepare(ROOT / "recipes" / "full.yaml")
    assert loaded.recipe.planner.type == "step_lite"
    built = build_stages(loaded.recipe, plugins)
    try:
        episodes = [e for e in built.environment.episodes() if e.episode_id in EPISODES]
        assert trace(built, plugins.hook, loaded.recipe, episodes, tmp_path) == GOLDEN_LEARNED
    finally:
        close_stages(built)
