"""The model-backed planners ``qwen_vl`` and ``openai``: prompt, ask the backend, parse.

Both are the same :class:`VLMPlanner` over a different backend. Each reply carries the
model's reasoning, its raw text, tokens in/out, latency and whether parsing fell back.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from step_framework.stages import BuildContext, StageBase
from step_framework.types import Decision, Episode, Interaction, PlannerInput, PlannerReply

from . import backends
from .backends import ChatBackend
from .params import GenerationParams, OpenAIPlannerParams, PromptParams, QwenVLPlannerParams
from .parser import DEFAULT_FALLBACK, parse_decision
from .prompts import Prompt, build_prompt


def known_categories(planner_input: PlannerInput) -> list[str]:
    """Category names the planner input mentions (for canonical object spelling)."""
    names: list[str] = []
    if planner_input.segmentation is not None:
        names += planner_input.segmentation.categories
    if planner_input.semantic_map is not None:
        names += planner_input.semantic_map.categories
    if planner_input.rendered_map is not None:
        names += [label.category for label in planner_input.rendered_map.labels]
    for subgoal in planner_input.subgoals:
        names += [n for n in (subgoal.target, subgoal.receptacle) if n]
    return list(dict.fromkeys(names))


def _put_into_receptacle(decision: Decision, planner_input: PlannerInput) -> Decision:
    """``put Apple`` names the held object; the interaction's target is where the subgoal aims
    (:attr:`~step_framework.types.Subgoal.aimed_at`)."""
    subgoal = planner_input.subgoal
    if decision.action != Interaction.PUT.value or subgoal is None or not subgoal.receptacle:
        return decision
    if decision.target in {planner_input.observation.held_object, subgoal.target}:
        return dataclasses.replace(decision, target=subgoal.aimed_at)
    return decision


def read_answer(text: str, planner_input: PlannerInput, prompt: Prompt, fallback_action: str = DEFAULT_FALLBACK,
                allow_navigate: bool = False) -> PlannerReply:
    """The planner's reading of a model answer to ``prompt``: the parser with the prompt's
    action space (markers only when the prompt showed them; ``navigate`` only when asked: the
    data engine's labels for a learner with that choice), then ``put`` aimed at the receptacle.
    The data engine checks teachers' texts with this very function."""
    parsed = parse_decision(
        text,
        categories=known_categories(planner_input),
        fallback_action=fallback_action,
        allow_markers=bool(prompt.meta.get("markers_shown")),
        allow_navigate=allow_navigate,
    )
    return dataclasses.replace(parsed, decision=_put_into_receptacle(parsed.decision, planner_input))


class VLMPlanner(StageBase):
    """Point-level planning with a vision-language model (eq. 7–8)."""

    def __init__(
        self,
        backend: ChatBackend,
        prompt: PromptParams,
        generation: GenerationParams,
        on_close: Any = None,
        fallback_action: str = "RotateLeft",
    ) -> None:
        self.backend = backend
        self.fallback_action = fallback_action
        self.prompt_params = prompt
        self.generation = generation
        self._on_close = on_close
        self._seed = generation.seed
        self._calls = 0

    def reset(self, episode: Episode) -> None:
        self._seed = self.generation.seed + episode.seed
        self._calls = 0

    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        prompt = build_prompt(planner_input, self.prompt_params)
        completion = self.backend.complete(prompt, self.generation, seed=self._seed + self._calls)
        self._calls += 1
        parsed = read_answer(completion.text, planner_input, prompt, self.fallback_action)
        return dataclasses.replace(
            parsed,
            tokens_in=completion.tokens_in,
            tokens_out=completion.tokens_out,
            latency_ms=round(completion.latency_ms, 3),
        )

    def close(self) -> None:
        if self._on_close is not None:
            self._on_close()
            self._on_close = None


def _planner(params: QwenVLPlannerParams | OpenAIPlannerParams) -> VLMPlanner:
    settings = backends.backend_settings(params)
    backend = backends.acquire(settings)
    return VLMPlanner(
        backend, params.prompt, params.generation, on_close=lambda: backends.release(settings),
        fallback_action=params.fallback_action,
    )


def make_qwen_vl_planner(params: QwenVLPlannerParams, context: BuildContext) -> VLMPlanner:
    """Factory of the ``qwen_vl`` planner."""
    return _planner(params)


def make_openai_planner(params: OpenAIPlannerParams, context: BuildContext) -> VLMPlanner:
    """Factory of the ``openai`` planner."""
    return _planner(params)
