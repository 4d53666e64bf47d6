"""Planner prompts mirroring the paper's inputs, with the ablation ladder as switches.

A prompt is a backend-neutral chat: a system turn with the rules and the answer format, and
one user turn holding up to two images (the egocentric view — raw or marker-prompted — and the
Annotated Semantic Map) followed by the text (instruction, subgoal, markers, history,
feedback). A stock Qwen2.5-VL checkpoint has one vision stream, so the map travels as the second
image of that turn; the STEP model's dual-stream encoder (eq. 4–6: a separate map encoder,
projector and boundary tokens) would take ``Prompt.map_image`` apart instead — the split is kept
on :class:`Prompt` for that reason.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from step_framework.types import BaseAction, Decision, Interaction, PlannerInput, Subgoal

from .params import PromptParams


@dataclass
class Prompt:
    """A chat ready for a backend.

    ``messages`` are ``{"role": ..., "content": [parts]}`` dicts; a part is
    ``{"type": "text", "text": str}`` or ``{"type": "image", "image": HxWx3 uint8 array}``.
    """

    messages: list[dict[str, Any]]
    view_image: np.ndarray | None = None
    map_image: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def images(self) -> list[np.ndarray]:
        """The images in the order they appear in the messages."""
        return [
            part["image"]
            for message in self.messages
            if isinstance(message["content"], list)
            for part in message["content"]
            if part["type"] == "image"
        ]

    def text(self) -> str:
        """All text parts joined (for logs and token estimates)."""
        chunks: list[str] = []
        for message in self.messages:
            content = message["content"]
            if isinstance(content, str):
                chunks.append(content)
            else:
                chunks.extend(part["text"] for part in content if part["type"] == "text")
        return "\n".join(chunks)


def text_prompt(system: str, user: str) -> Prompt:
    """A prompt without images."""
    return Prompt(
        [
            {"role": "system", "content": [{"type": "text", "text": system}]},
            {"role": "user", "content": [{"type": "text", "text": user}]},
        ]
    )


def downscale(image: np.ndarray, max_side: int, min_side: int = 28) -> np.ndarray:
    """``image`` resized so that its longer side is at most ``max_side`` (area filter).

    Images whose shorter side is under ``min_side`` are enlarged (nearest neighbour) to it:
    Qwen2-VL's processor rejects images smaller than one 28-pixel merged patch.
    """
    image = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
    h, w = image.shape[:2]
    if max(h, w) > max_side:
        scale, floor = max_side / max(h, w), 1
    elif min(h, w) < min_side:
        scale, floor = min_side / min(h, w), min_side
    else:
        return image
    from PIL import Image

    size = (max(floor, round(w * scale)), max(floor, round(h * scale)))
    resample = Image.Resampling.BOX if scale < 1 else Image.Resampling.NEAREST
    return np.asarray(Image.fromarray(image).resize(size, resample))


def action_space(params: PromptParams) -> list[str]:
    """The answers the planner may give, as the prompt spells them."""
    options = []
    if params.use_markers:
        options.append("Marker N (walk to the numbered marker N drawn on the floor of the view)")
    options += [
        "forward (move ahead 0.25 m)",
        "left (turn left 90 degrees)",
        "right (turn right 90 degrees)",
        "look_up (tilt the camera up 15 degrees)",
        "look_down (tilt the camera down 15 degrees)",
        "pickup <Object>",
        "put <Object> in <Receptacle>",
        "open <Object>",
        "close <Object>",
        "toggle_on <Object>",
        "toggle_off <Object>",
        "slice <Object>",
        "stop (the current subgoal is achieved)",
    ]
    return options


#: How the action space spells each base action.
BASE_ACTION_WORDS: dict[str, str] = {
    BaseAction.MOVE_AHEAD.value: "forward",
    BaseAction.ROTATE_LEFT.value: "left",
    BaseAction.ROTATE_RIGHT.value: "right",
    BaseAction.LOOK_UP.value: "look_up",
    BaseAction.LOOK_DOWN.value: "look_down",
}
INTERACTION_WORDS: dict[str, str] = {
    Interaction.PICKUP.value: "pickup",
    Interaction.PUT.value: "put",
    Interaction.OPEN.value: "open",
    Interaction.CLOSE.value: "close",
    Interaction.TOGGLE_ON.value: "toggle_on",
    Interaction.TOGGLE_OFF.value: "toggle_off",
    Interaction.SLICE.value: "slice",
}


def format_decision(decision: Decision, held_object: str | None = None) -> str:
    """A decision as the action space spells it (``Marker 3``, ``put Apple in Fridge``), the
    answer :func:`~step_plugins.vlm.parser.parse_decision` reads back to the same decision.
    ``put`` names ``held_object`` (the thing put down) before the receptacle."""
    if decision.kind == "marker":
        return f"Marker {decision.marker_id}"
    if decision.kind == "stop":
        return "stop"
    if decision.kind == "base_action":
        return BASE_ACTION_WORDS[str(decision.action)]
    if decision.kind == "interaction":
        verb = INTERACTION_WORDS[str(decision.action)]
        if verb == "put" and held_object:
            return f"put {held_object} in {decision.target}"
        return f"{verb} {decision.target}"
    if decision.kind == "navigate" and decision.target:  # not offered by the prompt: the data engine's walks
        return f"navigate {decision.target}"
    raise ValueError(f"decision kind {decision.kind!r} has no answer in the planner's action space")


def system_prompt(params: PromptParams) -> str:
    """Role, inputs and answer format for the given ablation switches."""
    inputs = []
    if params.use_rgb:
        if params.use_markers:
            inputs.append(
                "an egocentric view of what you see, with numbered markers drawn on the walkable floor"
            )
        else:
            inputs.append("an egocentric view of what you see")
    if params.use_map:
        inputs.append(
            "a top-down semantic map of what you have explored, rotated so that your heading points "
            "up; you are the red arrow, labels name objects, dark cells are obstacles"
        )
    seen = "; ".join(inputs) if inputs else "a text description of the task only"
    lines = [
        "You are a household robot that follows instructions step by step.",
        f"At every step you receive: {seen}; the instruction, the current subgoal and your recent actions.",
        "Choose exactly one next action from:",
        *[f"- {option}" for option in action_space(params)],
        "Object names are single CamelCase words such as Apple, CounterTop or Fridge.",
    ]
    if params.use_cot:
        lines += [
            "First reason briefly about where you are, where the target is on the map and in the "
            "view, and which choice brings you closer.",
            "Answer in this format:",
            "Thought: <your reasoning>",
            "Decision: <one action>",
        ]
    else:
        lines += ["Answer with one line only:", "Decision: <one action>"]
    return "\n".join(lines)


def describe_subgoal(subgoal: Subgoal) -> str:
    """``put Apple in Fridge`` style text of a subgoal (its own text when it has one)."""
    if subgoal.text:
        return subgoal.text
    parts = [subgoal.action, subgoal.target or ""]
    if subgoal.receptacle:
        parts += ["in", subgoal.receptacle]
    return " ".join(p for p in parts if p)


def _history_lines(history: Sequence[Decision], length: int) -> list[str]:
    if length == 0 or not history:
        return []
    recent = list(history)[-length:]
    first = len(history) - len(recent) + 1
    return [f"{first + i}. {decision.describe()}" for i, decision in enumerate(recent)]


def user_text(planner_input: PlannerInput, params: PromptParams, markers_shown: bool, map_shown: bool) -> str:
    """The user turn's text for one decision step."""
    lines = [f"Instruction: {planner_input.instruction}"]
    if planner_input.subgoal is not None:
        total = len(planner_input.subgoals) or 1
        lines.append(
            f"Current subgoal ({planner_input.subgoal_index + 1}/{total}): "
            f"{describe_subgoal(planner_input.subgoal)}"
        )
    held = planner_input.observation.held_object
    lines.append(f"Holding: {held or 'nothing'}")
    if markers_shown and params.list_markers:
        ids = sorted(planner_input.markers)
        lines.append(
            "Visible markers: " + (", ".join(str(i) for i in ids) if ids else "none (no walkable floor seen)")
        )
    if params.use_rgb:
        lines.append("Image 1 is your current view" + (" with markers." if markers_shown else "."))
    if map_shown:
        lines.append(f"Image {2 if params.use_rgb else 1} is the semantic map.")
    history = _history_lines(planner_input.history, params.history_length)
    if history:
        lines.append("Recent actions:")
        lines += history
    if planner_input.feedback:
        lines.append(f"Feedback on the last action: {planner_input.feedback}")
    lines.append("What is your next action?")
    return "\n".join(lines)


def build_prompt(planner_input: PlannerInput, params: PromptParams) -> Prompt:
    """The chat for one decision step, honouring the ablation switches.

    Switches fall back gracefully when an input is missing: without a marker prompter the
    raw view is shown and markers are not listed; without a renderer no map is sent.
    """
    view: np.ndarray | None = None
    markers_shown = False
    if params.use_rgb:
        if params.use_markers and planner_input.prompted_view is not None:
            view = planner_input.prompted_view
            markers_shown = True
        else:
            view = planner_input.observation.rgb
    map_image = None
    if params.use_map and planner_input.rendered_map is not None:
        map_image = planner_input.rendered_map.image
    content: list[dict[str, Any]] = []
    if view is not None:
        view = downscale(view, params.max_image_side)
        content.append({"type": "image", "image": view})
    if map_image is not None:
        map_image = downscale(map_image, params.max_image_side)
        content.append({"type": "image", "image": map_image})
    text = user_text(planner_input, params, markers_shown, map_image is not None)
    content.append({"type": "text", "text": text})
    shown = params.model_copy(update={"use_markers": markers_shown, "use_map": map_image is not None})
    messages = [
        {"role": "system", "content": [{"type": "text", "text": system_prompt(shown)}]},
        {"role": "user", "content": content},
    ]
    return Prompt(
        messages,
        view_image=view,
        map_image=map_image,
        meta={"markers_shown": markers_shown, "marker_ids": sorted(planner_input.markers), "cot": params.use_cot},
    )
