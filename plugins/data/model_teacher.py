"""The model-backed teacher and judge of the STEP-CoT data engine (eq. 10).

The teacher (f_teacher, Qwen3-VL-235B-A22B-Instruct in the paper) is shown what the planner is
shown: the same images and the same user text, plus the oracle answer and ground-truth hints
taken from the keyframe's :class:`~step_plugins.data.keyframe.Truth`. It writes the brief chain
of thought a household robot would think on the way to that answer. The judge (Φ_eval) asks a
model for a binary audit of such a text against the same facts.

Both run on the ``vlm`` plugin's chat backends: ``qwen_vl`` (a transformers checkpoint in this
process) or ``openai`` (any OpenAI-compatible server, e.g. vLLM). Backends come from
:func:`step_plugins.vlm.backends.acquire`, so a teacher and a judge (or a planner) configured
with the same backend settings share one loaded model per process.

This module is imported when the data plugin registers its components; it imports neither
torch nor transformers (the ``qwen_vl`` backend loads them when it is first built).
"""

from __future__ import annotations

import math
import re
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from step_framework.registry import StageRegistry
from step_framework.stages import BuildContext
from step_framework.types import Decision
from step_plugins.vlm import backends
from step_plugins.vlm.chat import ChatBackend
from step_plugins.vlm.params import GenerationParams, OpenAIBackendParams, PromptParams, QwenVLBackendParams
from step_plugins.vlm.prompts import Prompt, build_prompt, format_decision

from .components import PASS, TeacherText, Verdict
from .keyframe import Keyframe, bearing_deg, sector

#: Verdict reasons of :class:`VLMJudge`.
JUDGE_REJECTED = "judge_rejected"
JUDGE_UNPARSED = "judge_unparsed"
#: How much of the judge's answer a verdict keeps as its detail.
DETAIL_CHARS = 300

_THINK = re.compile(r"^\s*<think>.*?</think>", re.DOTALL)
_FIRST_WORD = re.compile(r"[A-Za-z]+")


# --------------------------------------------------------------------------- params


class VLMTeacherParams(BaseModel):
    """What a model-backed teacher adds to its backend's settings: decoding."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    generation: GenerationParams = Field(
        default_factory=lambda: GenerationParams(max_new_tokens=256), description="decoding (greedy by default)"
    )


class QwenVLTeacherParams(VLMTeacherParams, QwenVLBackendParams):
    """The ``qwen_vl`` teacher: a Qwen-VL checkpoint in-process writes each keyframe's reasoning."""


class OpenAITeacherParams(VLMTeacherParams, OpenAIBackendParams):
    """The ``openai`` teacher: an OpenAI-compatible server (e.g. vLLM serving Qwen3-VL-235B)
    writes each keyframe's reasoning."""


class VLMJudgeParams(BaseModel):
    """What a model-backed judge adds to its backend's settings: decoding, and the prompt
    switches used to rebuild the planner's view when the caller does not pass its prompt."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    generation: GenerationParams = Field(
        default_factory=lambda: GenerationParams(max_new_tokens=64), description="decoding (greedy by default)"
    )
    prompt: PromptParams = Field(
        default_factory=PromptParams,
        description="planner prompt switches, for the images and text shown when no prompt is passed",
    )


class QwenVLJudgeParams(VLMJudgeParams, QwenVLBackendParams):
    """The ``qwen_vl`` judge: a Qwen-VL checkpoint in-process audits each teacher text."""


class OpenAIJudgeParams(VLMJudgeParams, OpenAIBackendParams):
    """The ``openai`` judge: an OpenAI-compatible server audits each teacher text."""


# --------------------------------------------------------------------------- texts


def _held(keyframe: Keyframe) -> str | None:
    return keyframe.truth.held or keyframe.planner_input.observation.held_object


def _where(keyframe: Keyframe, x: float, y: float) -> str:
    pose = keyframe.truth.pose
    bearing = bearing_deg(pose, x, y)
    distance = math.hypot(x - pose.x, y - pose.y)
    return f"{distance:.1f} m away, {sector(bearing)} of you (bearing {bearing:.0f}°, clockwise from straight ahead)"


def ground_truth_facts(keyframe: Keyframe, label: Decision) -> list[str]:
    """The privileged facts a teacher and a judge are given, one line each: what the view
    shows, what is held, where the subgoal's objects are, and where the chosen marker is."""
    truth, vocabulary = keyframe.truth, keyframe.vocabulary
    visible = sorted(c for c in truth.visible_categories() if c not in vocabulary.structural)
    facts = [
        "Objects visible in the view: " + (", ".join(visible) if visible else "none"),
        f"Holding: {_held(keyframe) or 'nothing'}",
    ]
    subgoal = keyframe.subgoal
    names = [n for n in (subgoal.target, subgoal.receptacle) if n] if subgoal is not None else []
    nearest = {}
    for name in dict.fromkeys(names):
        found = truth.nearest(name)
        if found is None:
            facts.append(f"{name}: none in the scene")
            continue
        nearest[name] = found
        seen = "visible in the view" if name in truth.visible_categories() else "not visible in the view"
        facts.append(f"Nearest {name}: {_where(keyframe, found.center[0], found.center[1])}; {seen}")
    marker = keyframe.planner_input.markers.get(label.marker_id) if label.kind == "marker" else None
    if marker is not None:
        x, y = marker.world[0], marker.world[1]
        line = f"Marker {marker.marker_id}: {_where(keyframe, x, y)}"
        if names and names[0] in nearest:
            goal = nearest[names[0]].center
            line += f"; {math.hypot(goal[0] - x, goal[1] - y):.1f} m from the nearest {names[0]}"
        facts.append(line)
    return facts


def _user_text(prompt: Prompt) -> str:
    """The planner prompt's user text (its last user turn, text parts only)."""
    for message in reversed(prompt.messages):
        if message["role"] == "user":
            content = message["content"]
            if isinstance(content, str):
                return content
            return "\n".join(part["text"] for part in content if part["type"] == "text")
    return ""


def _system_text(prompt: Prompt) -> str:
    for message in prompt.messages:
        if message["role"] == "system":
            content = message["content"]
            if isinstance(content, str):
                return content
            return "\n".join(part["text"] for part in content if part["type"] == "text")
    return ""


def _image_parts(prompt: Prompt) -> list[dict[str, Any]]:
    return [{"type": "image", "image": image} for image in prompt.images()]


def _chat(system: str, prompt: Prompt, user: str) -> Prompt:
    """A two-turn chat: ``system``, then ``prompt``'s images and ``user``."""
    return Prompt(
        [
            {"role": "system", "content": [{"type": "text", "text": system}]},
            {"role": "user", "content": [*_image_parts(prompt), {"type": "text", "text": user}]},
        ],
        view_image=prompt.view_image,
        map_image=prompt.map_image,
        meta=dict(prompt.meta),
    )


TEACHER_SYSTEM = (
    "You write training data for the planner of a household robot. You are shown exactly what the "
    "robot is shown (its images and its text), the correct next action and ground-truth facts about "
    "the scene. Write the brief chain of thought (two to four sentences) the robot would think before "
    "that action: where it is, where the current subgoal's target is in the view and on the map, and "
    "why the given action brings it closer or completes the subgoal. Ground every claim in the images "
    "and agree with the facts; speak as the robot looking at its view and map, and never mention the "
    "facts, a given answer or ground truth. On the map the robot's heading points up, so ahead is up "
    "and right is right. Answer in exactly this format:\n"
    "Thought: <the reasoning>\n"
    "Decision: <the correct action, exactly as given>\n"
    "The robot's planner works under these rules:\n"
)


def teacher_prompt(keyframe: Keyframe, label: Decision, prompt: Prompt) -> Prompt:
    """The teacher's chat for ``keyframe``: the planner's images and text, the oracle answer
    ``label`` and the ground-truth hints."""
    answer = format_decision(label, _held(keyframe))
    user = "\n".join(
        [
            "What the robot is shown (with the images above):",
            "---",
            _user_text(prompt),
            "---",
            f"Correct action: {answer}",
            "Ground-truth facts (use them to reason correctly; do not cite them):",
            *[f"- {fact}" for fact in ground_truth_facts(keyframe, label)],
            f"Write the robot's thought now, then end with the line: Decision: {answer}",
        ]
    )
    return _chat(TEACHER_SYSTEM + _system_text(prompt), prompt, user)


JUDGE_SYSTEM = (
    "You audit training data for the planner of a household robot. You are shown what the robot is "
    "shown (its images and its text), a candidate reasoning with its decision, the correct action and "
    "ground-truth facts about the scene. The candidate is good only if its decision is the correct "
    "action, it agrees with the facts (the objects it says it sees are visible, the directions and "
    "distances it gives are right, it holds what the robot holds) and it is grounded in the images. "
    "Answer with yes or no as the very first word, then one short sentence saying why."
)


def judge_prompt(keyframe: Keyframe, label: Decision, text: str, prompt: Prompt) -> Prompt:
    """The judge's chat: the planner's images and text, the teacher's ``text``, the correct
    action ``label`` and the ground-truth facts."""
    user = "\n".join(
        [
            "What the robot is shown (with the images above):",
            "---",
            _user_text(prompt),
            "---",
            "Candidate reasoning:",
            "---",
            text.strip(),
            "---",
            f"Correct action: {format_decision(label, _held(keyframe))}",
            "Ground-truth facts:",
            *[f"- {fact}" for fact in ground_truth_facts(keyframe, label)],
            "Is the candidate correct and grounded? Answer yes or no first.",
        ]
    )
    return _chat(JUDGE_SYSTEM, prompt, user)


def strip_thinking(text: str) -> str:
    """``text`` without a leading ``<think>...</think>`` block (reasoning models emit one)."""
    return _THINK.sub("", text, count=1).strip()


def parse_verdict(text: str) -> Verdict:
    """A judge's answer as a verdict: first word ``yes`` passes, ``no`` is
    :data:`JUDGE_REJECTED`, anything else :data:`JUDGE_UNPARSED` (case-insensitive; markdown
    and punctuation around the word are ignored)."""
    answer = strip_thinking(text)
    first = _FIRST_WORD.search(answer)
    word = first.group(0).lower() if first and not answer[: first.start()].strip("*_#>`\"' \t\n") else ""
    if word == "yes":
        return PASS
    detail = answer[:DETAIL_CHARS]
    return Verdict(JUDGE_REJECTED if word == "no" else JUDGE_UNPARSED, detail=detail)


# --------------------------------------------------------------------------- components


def _seed(generation: GenerationParams, keyframe: Keyframe) -> int:
    """The same keyframe gets the same seed whatever order (or process) it is handled in."""
    return generation.seed + keyframe.episode.seed + keyframe.step


class VLMTeacher:
    """Writes a keyframe's chain of thought with a vision-language model (f_teacher, eq. 10)."""

    def __init__(self, backend: ChatBackend, generation: GenerationParams, on_close: Any = None) -> None:
        self.backend = backend
        self.generation = generation
        self._on_close = on_close

    def write(self, keyframe: Keyframe, label: Decision, prompt: Prompt) -> TeacherText:
        """The assistant turn for ``keyframe`` ending in ``Decision: <label>``."""
        chat = teacher_prompt(keyframe, label, prompt)
        completion = self.backend.complete(chat, self.generation, seed=_seed(self.generation, keyframe))
        return TeacherText(strip_thinking(completion.text), completion.tokens_in, completion.tokens_out)

    def close(self) -> None:
        """Release the backend (the last user of a shared model unloads it)."""
        if self._on_close is not None:
            self._on_close()
            self._on_close = None


class VLMJudge:
    """Audits a teacher's text with a vision-language model: a yes/no answer (Φ_eval, eq. 10)."""

    def __init__(
        self, backend: ChatBackend, generation: GenerationParams, prompt: PromptParams, on_close: Any = None
    ) -> None:
        self.backend = backend
        self.generation = generation
        self.prompt_params = prompt
        self._on_close = on_close

    def judge(self, keyframe: Keyframe, label: Decision, text: str, prompt: Prompt | None = None) -> Verdict:
        """Pass, :data:`JUDGE_REJECTED` (the model said no) or :data:`JUDGE_UNPARSED`.

        ``prompt`` is the planner prompt the sample trains on; without it the planner's view is
        rebuilt from ``keyframe.planner_input`` with this judge's prompt switches."""
        if prompt is None:
            prompt = build_prompt(keyframe.planner_input, self.prompt_params)
        chat = judge_prompt(keyframe, label, text, prompt)
        completion = self.backend.complete(chat, self.generation, seed=_seed(self.generation, keyframe))
        return parse_verdict(completion.text)

    def close(self) -> None:
        """Release the backend (the last user of a shared model unloads it)."""
        if self._on_close is not None:
            self._on_close()
            self._on_close = None


def _teacher(params: QwenVLTeacherParams | OpenAITeacherParams) -> VLMTeacher:
    settings = backends.backend_settings(params)
    backend = backends.acquire(settings)
    return VLMTeacher(backend, params.generation, on_close=lambda: backends.release(settings))


def _judge(params: QwenVLJudgeParams | OpenAIJudgeParams) -> VLMJudge:
    settings = backends.backend_settings(params)
    backend = backends.acquire(settings)
    return VLMJudge(backend, params.generation, params.prompt, on_close=lambda: backends.release(settings))


def make_qwen_vl_teacher(params: QwenVLTeacherParams, context: BuildContext) -> VLMTeacher:
    """Factory of the ``qwen_vl`` teacher."""
    return _teacher(params)


def make_openai_teacher(params: OpenAITeacherParams, context: BuildContext) -> VLMTeacher:
    """Factory of the ``openai`` teacher."""
    return _teacher(params)


def make_qwen_vl_judge(params: QwenVLJudgeParams, context: BuildContext) -> VLMJudge:
    """Factory of the ``qwen_vl`` judge."""
    return _judge(params)


def make_openai_judge(params: OpenAIJudgeParams, context: BuildContext) -> VLMJudge:
    """Factory of the ``openai`` judge."""
    return _judge(params)


def register(registry: StageRegistry) -> None:
    """Registers the teachers and judges ``qwen_vl`` and ``openai``."""
    module = "step_plugins.data.model_teacher"
    registry.add(
        "teacher", "qwen_vl", f"{module}:make_qwen_vl_teacher", params=QwenVLTeacherParams,
        summary="a Qwen-VL checkpoint (transformers) writes the reasoning that leads to each label",
    )
    registry.add(
        "teacher", "openai", f"{module}:make_openai_teacher", params=OpenAITeacherParams,
        summary="an OpenAI-compatible server (vLLM: Qwen3-VL-235B) writes the reasoning that leads to each label",
    )
    registry.add(
        "judge", "qwen_vl", f"{module}:make_qwen_vl_judge", params=QwenVLJudgeParams,
        summary="a Qwen-VL checkpoint (transformers) audits each teacher text: yes or no",
    )
    registry.add(
        "judge", "openai", f"{module}:make_openai_judge", params=OpenAIJudgeParams,
        summary="an OpenAI-compatible server audits each teacher text: yes or no",
    )
