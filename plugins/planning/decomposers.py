"""The `oracle` and `rules` task decomposers."""

from __future__ import annotations

from step_framework.stages import BuildContext, StageBase
from step_framework.types import Episode, EpisodeSpec, Subgoal

from step_framework.errors import UserError

from .language import Lexicon, parse, parse_step
from .params import RulesParams
from .subgoals import expand


class OracleDecomposer(StageBase):
    """The episode's ground-truth subgoals (the paper's "Oracle Goal" setting; privileged)."""

    def decompose(self, episode: Episode) -> list[Subgoal]:
        if not isinstance(episode, EpisodeSpec):
            raise UserError("task_decomposer 'oracle' got no ground truth: it must be registered as privileged")
        return list(episode.subgoals)


class RulesDecomposer(StageBase):
    """Parses the instruction (templates and paraphrases) into primitive subgoals, no model."""

    def __init__(self, params: RulesParams, lexicon: Lexicon) -> None:
        self.params = params
        self.lexicon = lexicon

    def decompose(self, episode: Episode) -> list[Subgoal]:
        steps = episode.step_instructions if self.params.use_step_instructions else ()
        if steps:
            return self._from_steps(list(steps)) or self._from_goal(episode.instruction)
        return self._from_goal(episode.instruction)

    def _from_goal(self, text: str) -> list[Subgoal]:
        task = parse(text, self.lexicon)
        return expand(task, self.lexicon.vocabulary) if task else []

    def _from_steps(self, sentences: list[str]) -> list[Subgoal]:
        out: list[Subgoal] = []
        for sentence in sentences:
            subgoal = parse_step(sentence, self.lexicon)
            if subgoal is None:
                return []
            out.append(subgoal)
        return out


def build_oracle(params: object, context: BuildContext) -> OracleDecomposer:
    """Factory registered as task_decomposer ``oracle``."""
    return OracleDecomposer()


def build_rules(params: RulesParams, context: BuildContext) -> RulesDecomposer:
    """Factory registered as task_decomposer ``rules``; uses the environment's vocabulary."""
    vocabulary = context.vocabulary()
    if vocabulary is None:
        raise UserError("task_decomposer 'rules' needs an environment to read its vocabulary from",
                        hint="name an environment in the recipe")
    return RulesDecomposer(params, Lexicon(vocabulary))
