"""step_framework.outcomes: the outcome of each decision, learned from the next call's input."""

from __future__ import annotations

import dataclasses

import numpy as np

from step_framework.outcomes import DecisionOutcomes
from step_framework.types import Decision, EpisodeSpec, FailureCode, Observation, PlannerInput, Pose2D, Subgoal


def test_each_outcome_is_learned_from_the_next_call():
    episode = EpisodeSpec("e", "objectnav", "Find a bowl.", (Subgoal("navigate", "Bowl"),))
    observation = Observation(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4), np.float32), np.eye(3), np.eye(4),
                              Pose2D(0, 0, 0))
    first = PlannerInput("Find a bowl.", observation, episode.public())
    walk, stop = Decision(kind="marker", marker_id=1), Decision(kind="stop")
    outcomes = DecisionOutcomes()
    seen = [outcomes.update(first),
            outcomes.update(dataclasses.replace(first, history=[walk], failure=FailureCode.UNREACHABLE)),
            outcomes.update(dataclasses.replace(first, history=[walk, stop]))]
    assert seen == [[], [FailureCode.UNREACHABLE], [FailureCode.UNREACHABLE, None]]
    outcomes.clear()
    assert outcomes.update(dataclasses.replace(first, history=[walk])) == [None]


