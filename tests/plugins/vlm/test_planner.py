"""VLMPlanner's own logic over a scripted backend: parsing context, seeds, put targets, fallback."""

from __future__ import annotations

from dataclasses import replace

import pytest

from step_framework.types import PlannerReply, Subgoal, ends_subgoal
from step_plugins.vlm.chat import Completion
from step_plugins.vlm.params import GenerationParams, PromptParams
from step_plugins.vlm.planner import VLMPlanner


class Scripted:
    """Answers each prompt with the next scripted text and records what it was asked."""

    def __init__(self, *answers: str) -> None:
        self.answers = list(answers)
        self.calls: list[tuple[object, int]] = []

    def complete(self, prompt, generation, seed):
        self.calls.append((prompt, seed))
        return Completion(self.answers.pop(0), tokens_in=100, tokens_out=7, latency_ms=12.5)

    def close(self):
        pass


def test_costs_and_seeds(make_planner_input):
    backend = Scripted("Decision: Marker 1", "Decision: left")
    planner = VLMPlanner(backend, PromptParams(), GenerationParams(seed=10))
    planner_input = make_planner_input()
    planner.reset(planner_input.episode)
    first = planner.decide(planner_input)
    second = planner.decide(planner_input)
    assert isinstance(first, PlannerReply)
    assert first.decision.describe() == "marker 1" and second.decision.describe() == "RotateLeft"
    assert (first.tokens_in, first.tokens_out, first.latency_ms) == (100, 7, 12.5)
    assert first.raw_text == "Decision: Marker 1" and not first.parse_failed
    with pytest.raises(AttributeError):
        first.decision.kind = "stop"  # replies and decisions are frozen
    assert [seed for _, seed in backend.calls] == [13, 14]  # generation seed + episode seed + call index


def test_markers_are_refused_when_not_shown(make_planner_input):
    planner = VLMPlanner(Scripted("Decision: Marker 1"), PromptParams(use_markers=False), GenerationParams(),
                         fallback_action="RotateRight")
    reply = planner.decide(make_planner_input())
    assert reply.parse_failed and reply.decision.action == "RotateRight"


def test_put_targets_the_subgoal_receptacle(make_planner_input):
    planner_input = make_planner_input(subgoal=Subgoal("put", "Apple", "Fridge"))
    planner_input.observation = replace(planner_input.observation, held_object="Apple")
    reply = VLMPlanner(Scripted("Decision: put Apple"), PromptParams(), GenerationParams()).decide(planner_input)
    assert reply.decision.describe() == "PutObject Fridge"
    assert ends_subgoal(planner_input.subgoal, reply.decision, succeeded=True)


def test_object_names_follow_the_segmentation_vocabulary(make_planner_input):
    import numpy as np

    from step_framework.types import Segmentation

    segmentation = Segmentation(np.zeros((2, 2), np.int32), ("Floor", "CounterTop"), np.zeros((2, 2), bool))
    planner_input = make_planner_input(segmentation=segmentation)
    reply = VLMPlanner(Scripted("Decision: open the counter top"), PromptParams(), GenerationParams()).decide(
        planner_input
    )
    assert reply.decision.target == "CounterTop"
