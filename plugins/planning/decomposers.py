"""The `oracle` and `rules` task decomposers."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Episode, EpisodeSpec, Subgoal

from .language import Lexicon, Unparsed, read, read_step
from .params import RulesParams
from .subgoals import expand

log = logging.getLogger(__name__)


class OracleDecomposer(StageBase):
    """The episode's ground-truth subgoals (the paper's "Oracle Goal" setting; privileged)."""

    def decompose(self, episode: Episode) -> list[Subgoal]:
        if not isinstance(episode, EpisodeSpec):
            raise UserError("task_decomposer 'oracle' got no ground truth: it must be registered as privileged")
        return list(episode.subgoals)


@dataclass(frozen=True)
class Decomposition:
    """What the rules made of an episode: its subgoals, or why there are none.

    ``failure`` says why ``subgoals`` is empty (None when there are subgoals); the loop sees
    only the subgoals: an empty list, and the planner works from the instruction alone.
    """

    subgoals: tuple[Subgoal, ...] = ()
    failure: Unparsed | None = None


class RulesDecomposer(StageBase):
    """Parses the instruction (the train splits' wording and paraphrases) into primitive subgoals, no model."""

    def __init__(self, params: RulesParams, lexicon: Lexicon) -> None:
        self.params = params
        self.lexicon = lexicon

    def decompose(self, episode: Episode) -> list[Subgoal]:
        outcome = self.attempt(episode)
        if outcome.failure is not None:
            log.debug("rules: episode %s not decomposed: %s", episode.episode_id, outcome.failure)
        return list(outcome.subgoals)

    def attempt(self, episode: Episode) -> Decomposition:
        """The episode's subgoals, or the reason the rules could not read it."""
        steps = episode.step_instructions if self.params.use_step_instructions else ()
        if steps:
            from_steps = self._from_steps(list(steps))
            if from_steps.subgoals:
                return from_steps
        return self._from_goal(episode.instruction)

    def _from_goal(self, text: str) -> Decomposition:
        task = read(text, self.lexicon)
        if isinstance(task, Unparsed):
            return Decomposition(failure=task)
        return Decomposition(tuple(expand(task, self.lexicon.vocabulary)))  # read() always names an object

    def _from_steps(self, sentences: list[str]) -> Decomposition:
        out: list[Subgoal] = []
        for sentence in sentences:
            subgoal = read_step(sentence, self.lexicon)
            if isinstance(subgoal, Unparsed):
                return Decomposition(failure=subgoal)
            out.append(subgoal)
        return Decomposition(tuple(out))


def build_oracle(params: object, context: BuildContext) -> OracleDecomposer:
    """Factory registered as task_decomposer ``oracle``."""
    return OracleDecomposer()


def build_rules(params: RulesParams, context: BuildContext) -> RulesDecomposer:
    """Factory registered as task_decomposer ``rules``; uses the environment's public vocabulary."""
    vocabulary = context.vocabulary()
    if vocabulary is None:
        raise UserError("task_decomposer 'rules' needs an environment to read its vocabulary from",
                        hint="name an environment in the recipe")
    return RulesDecomposer(params, Lexicon(vocabulary))
