"""The template teacher and the rule judge on a hand-made keyframe: true claims pass, false ones
are caught by reason, and the teacher's answer reads back as its label."""

from __future__ import annotations

import numpy as np
import pytest

from step_framework.types import Decision, EpisodeSpec, Marker, Observation, PlannerInput, Pose2D, SceneObject, Subgoal
from step_plugins.data.judges import RulesJudge, RulesJudgeParams, directions, mentioned
from step_plugins.data.keyframe import Keyframe, Truth
from step_plugins.data.samples import same_decision
from step_plugins.data.teachers import TemplateTeacher
from step_plugins.sapien_env.vocabulary import VOCABULARY
from step_plugins.vlm.params import PromptParams
from step_plugins.vlm.planner import read_answer
from step_plugins.vlm.prompts import build_prompt

# agent at the origin facing +x; the apple 2 m ahead and 1 m to the left (front-left), the fridge behind
APPLE = SceneObject(7, "Apple", (1.9, 0.9, 0.9), (2.1, 1.1, 1.0))
FRIDGE = SceneObject(3, "Fridge", (-2.5, -0.4, 0.0), (-2.0, 0.4, 1.8))


def _keyframe(visible: dict[int, str]) -> Keyframe:
    episode = EpisodeSpec("e0", "pick_and_place_simple", "Put an apple in the fridge.",
                          subgoals=(Subgoal("navigate", "Apple"), Subgoal("pickup", "Apple")))
    observation = Observation(rgb=np.zeros((48, 64, 3), np.uint8), depth=np.zeros((48, 64), np.float32),
                              intrinsics=np.eye(3), camera_to_world=np.eye(4), pose=Pose2D(0.0, 0.0, 0.0))
    markers = {1: Marker(1, (30.0, 40.0), (1.0, 0.5, 0.0)), 2: Marker(2, (50.0, 40.0), (1.0, -0.5, 0.0))}
    planner_input = PlannerInput(episode.instruction, observation, episode.public(), subgoal=episode.subgoals[0],
                                 subgoals=episode.subgoals, prompted_view=observation.rgb, markers=markers)
    truth = Truth(Pose2D(0.0, 0.0, 0.0), (APPLE, FRIDGE), visible)
    return Keyframe(episode, 0, 0, planner_input, truth, VOCABULARY)


JUDGE = RulesJudge(RulesJudgeParams())
MARKER_1 = Decision(kind="marker", marker_id=1)


@pytest.mark.parametrize("visible", [{7: "Apple"}, {}])
@pytest.mark.parametrize("label", [MARKER_1, Decision(kind="base_action", action="RotateLeft"), Decision(kind="stop")])
def test_template_text_passes_the_judge_and_reads_back_as_its_label(visible, label):
    keyframe = _keyframe(visible)
    prompt = build_prompt(keyframe.planner_input, PromptParams())
    text = TemplateTeacher().write(keyframe, label, prompt).text
    assert JUDGE.judge(keyframe, label, text).passed, text
    assert same_decision(read_answer(text, keyframe.planner_input, prompt).decision, label), text
    if visible:
        assert "front-left" in text  # the apple's true sector
    else:
        assert "not found the Apple" in text  # never locates what the planner cannot know


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("Thought: In the view I see Apple and Fridge.\nDecision: Marker 1", "wrong_visible"),
        ("Thought: The Apple is to my back-right.\nDecision: Marker 1", "wrong_direction"),
        ("Thought: The Fridge is straight ahead of me.\nDecision: Marker 1", "wrong_direction"),
        ("Thought: Marker 2 is to my front-left.\nDecision: Marker 2", "wrong_marker_direction"),
        ("Thought: Marker 9 leads there.\nDecision: Marker 9", "unknown_marker"),
    ],
)
def test_false_claims_are_rejected_by_reason(text, reason):
    verdict = JUDGE.judge(_keyframe({7: "Apple"}), MARKER_1, text)
    assert verdict.reason == reason, verdict


def test_true_claims_and_negated_sentences_pass():
    text = ("Thought: In the view I see Apple. The Apple is to my front-left. The Fridge is behind me. "
            "Marker 1 is to my front-left. I do not see the Fridge to my right.\nDecision: Marker 1")
    assert JUDGE.judge(_keyframe({7: "Apple"}), MARKER_1, text).passed


def test_mentions_and_directions_are_read_from_free_text():
    assert mentioned("the counter top next to the Fridge", VOCABULARY.categories) == ["CounterTop", "Fridge"]
    assert directions("it is ahead and to the left") == ["front-left"]
    assert directions("behind me, then to my right") == ["back", "right"]
