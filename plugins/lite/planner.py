"""The ``step_lite`` planner stage: STEP-lite's network deciding from the prompt a VLM would get."""

from __future__ import annotations

import time
import numpy as np
import torch

from step_framework.stages import BuildContext, StageBase
from step_framework.types import SUBGOAL_INTERACTIONS, BaseAction, Decision, Episode, PlannerInput, PlannerReply
from step_plugins.data.keyframe import SECTORS
from step_plugins.vlm.params import PromptParams
from step_plugins.vlm.pointing import prompt_points
from step_plugins.vlm.prompts import build_prompt

from .features import CHOICES, INTERACT, MARKER, STOP, Categories, LiteInput, encode
from .model import StepLite
from .params import StepLiteParams
from .weights import load


def encode_input(planner_input: PlannerInput, categories: Categories, prompt_params: PromptParams) -> LiteInput:
    """The network's input for one decision, computed live from the prompt a VLM planner would
    get: exactly what the data engine's sample of the same moment encodes to."""
    prompt = build_prompt(planner_input, prompt_params)
    points = prompt_points(planner_input, prompt.view_image, prompt.map_image)
    subgoal = planner_input.subgoal
    spec = None if subgoal is None else {"action": subgoal.action, "target": subgoal.target,
                                         "receptacle": subgoal.receptacle}
    return encode(prompt.view_image, prompt.map_image, points, categories, spec,
                  planner_input.observation.held_object, [d.describe() for d in planner_input.history])


def batch_of(encoded: LiteInput, device: torch.device | str = "cpu") -> dict[str, torch.Tensor]:
    """A batch of one encoded input."""
    return {name: torch.from_numpy(np.ascontiguousarray(value)[None]).to(device) for name, value in vars(encoded).items()}


class StepLitePlanner(StageBase):
    """Decides with a :class:`~step_plugins.lite.model.StepLite` network (argmax, deterministic)."""

    def __init__(self, model: StepLite, params: StepLiteParams) -> None:
        self.model = model.to(params.device)
        self.params = params
        self.categories = Categories(model.config.categories)
        if params.threads and params.device == "cpu":
            torch.set_num_threads(params.threads)

    def reset(self, episode: Episode) -> None:
        pass

    def encode(self, planner_input: PlannerInput) -> LiteInput:
        return encode_input(planner_input, self.categories, self.params.prompt)

    @torch.no_grad()
    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        started = time.perf_counter()
        encoded = self.encode(planner_input)
        out = self.model(batch_of(encoded, self.params.device))
        kind = out["kind"][0].clone()
        interaction = SUBGOAL_INTERACTIONS.get(planner_input.subgoal.action) if planner_input.subgoal else None
        if interaction is None:
            kind[INTERACT] = float("-inf")
        choice = int(kind.argmax())
        probs = torch.softmax(kind, dim=0)
        decision = self._decision(choice, out["markers"][0], encoded, planner_input, interaction)
        known = torch.sigmoid(out["known"][0])
        reasoning = (f"target known {known[0]:.2f}, in view {known[1]:.2f}, sector {SECTORS[int(out['sector'][0].argmax())]}; "
                     f"{CHOICES[choice]} p={probs[choice]:.2f}")
        return PlannerReply(decision=decision, reasoning=reasoning,
                            latency_ms=round((time.perf_counter() - started) * 1000.0, 3))

    @staticmethod
    def _decision(choice: int, scores: torch.Tensor, encoded: LiteInput, planner_input: PlannerInput,
                  interaction: str | None) -> Decision:
        if choice == MARKER:
            return Decision(kind="marker", marker_id=int(encoded.marker_ids[int(scores.argmax())]))
        if choice == STOP:
            return Decision(kind="stop")
        if choice == INTERACT:
            subgoal = planner_input.subgoal
            assert subgoal is not None and interaction is not None
            target = subgoal.receptacle if subgoal.action == "put" and subgoal.receptacle else subgoal.target
            return Decision(kind="interaction", action=interaction, target=target)
        return Decision(kind="base_action", action=BaseAction(CHOICES[choice]).value)


def make_step_lite_planner(params: StepLiteParams, context: BuildContext) -> StepLitePlanner:
    """Factory of the ``step_lite`` planner."""
    return StepLitePlanner(load(params.weights, params.sha256), params)
