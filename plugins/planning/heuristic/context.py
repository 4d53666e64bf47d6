"""Everything one decision reads and writes, passed to the planner's pieces."""

from __future__ import annotations

from dataclasses import dataclass

from step_framework.types import PlannerInput
from step_framework.vocabulary import Vocabulary

from ..params import HeuristicParams
from .memory import EpisodeMemory, SubgoalMemory


@dataclass
class Context:
    """One decision's input, its chain of thought so far, the planner's settings and memory."""

    inp: PlannerInput
    thoughts: list[str]
    params: HeuristicParams
    vocabulary: Vocabulary  # the environment's household facts
    episode: EpisodeMemory
    subgoal: SubgoalMemory

    def think(self, thought: str) -> None:
        """Add a sentence to the chain of thought."""
        self.thoughts.append(thought)
