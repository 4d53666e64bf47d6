"""The ``vlm`` task decomposer: the planner's model breaks an instruction into subgoals.

The model is asked for a numbered list of primitive steps (``1. navigate Apple``, ``2. pickup
Apple``, ``3. put Apple in Fridge``). ``clean``/``heat``/``cool`` steps are accepted and expanded
into primitives the environment's way (its vocabulary's expansions). When nothing can be parsed the episode gets one subgoal,
``follow_instruction``, whose text is the whole instruction, so the planner still runs.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import SUBGOAL_VERBS, Episode, Subgoal
from step_framework.vocabulary import MACROS, Vocabulary

from . import backends
from .backends import ChatBackend
from .params import GenerationParams, VLMDecomposerParams
from .parser import category_index, object_phrase
from .prompts import text_prompt

#: Verb spellings the decomposer accepts (the core's table), and the subgoal action each means.
VERBS: dict[str, str] = {verb: action for action, verbs in SUBGOAL_VERBS for verb in verbs}
_VERB = re.compile(
    r"^(?:" + "|".join(re.escape(v) for v in sorted(VERBS, key=len, reverse=True)) + r")\b", re.IGNORECASE
)
_ITEM = re.compile(r"^\s*(?:step\s*)?(?:\d+\s*[.):]|[-*•])\s*(.+?)\s*$", re.IGNORECASE)

log = logging.getLogger(__name__)

PRIMITIVES = ("navigate", "pickup", "put", "open", "close", "toggle_on", "toggle_off", "slice")
#: The macro steps the model may write (clean/heat/cool); ``slice`` is a primitive step here,
#: not the vocabulary's knife-fetching macro.
EXPANDED = tuple(m for m in MACROS if m not in PRIMITIVES)


SYSTEM = "\n".join(
    [
        "You are a household robot's task planner. Break the instruction into a numbered list of steps.",
        "Use only these step forms, one per line:",
        "navigate <Object>, pickup <Object>, put <Object> in <Receptacle>, open <Object>, close <Object>,",
        "toggle_on <Object>, toggle_off <Object>, slice <Object>, clean <Object>, heat <Object>, cool <Object>.",
        "Navigate to an object before acting on it. Object names are CamelCase, e.g. Apple, CounterTop.",
        "Answer with the list only, e.g.:",
        "1. navigate Apple",
        "2. pickup Apple",
        "3. navigate Fridge",
        "4. put Apple in Fridge",
    ]
)


def parse_subgoals(text: str, vocabulary: Vocabulary) -> list[Subgoal]:
    """Subgoals from a numbered (or bulleted, or one-per-line) list; unparseable lines are skipped.

    Never raises; ``clean``/``heat``/``cool`` are expanded with the vocabulary's expansions.
    """
    raw = text if isinstance(text, str) else str(text)
    index = category_index(vocabulary.categories)
    lines = raw.splitlines()
    items = [m.group(1) for m in map(_ITEM.match, lines) if m]
    if not items:
        items = [line.strip() for line in lines if line.strip()]
    subgoals: list[Subgoal] = []
    for item in items:
        item = item.strip().strip("*`").strip()
        verb = _VERB.match(item)
        if verb is None:
            continue
        action = VERBS[verb.group(0).lower()]
        obj, receptacle = object_phrase(item[verb.end() :], index)
        if obj is None:
            continue
        if action in EXPANDED:
            subgoals += vocabulary.expand(action, obj)
        elif action == "put":
            if receptacle is None:
                continue
            subgoals.append(Subgoal("put", obj, receptacle))
        else:
            subgoals.append(Subgoal(action, obj))
    return subgoals


class VLMTaskDecomposer(StageBase):
    """Asks a chat backend to decompose each episode's instruction."""

    def __init__(
        self,
        backend: ChatBackend,
        generation: GenerationParams,
        vocabulary: Vocabulary,
        max_subgoals: int = 32,
        on_close: Callable[[], None] | None = None,
    ) -> None:
        self.backend = backend
        self.generation = generation
        self.vocabulary = vocabulary
        self.categories = vocabulary.categories
        self.max_subgoals = max_subgoals
        self._on_close = on_close
        self.last_text = ""
        self.last_parse_failed = False

    def prompt_text(self, instruction: str) -> str:
        lines = [f"Instruction: {instruction}"]
        if self.categories:
            lines.append("Known object names: " + ", ".join(self.categories))
        lines.append("Steps:")
        return "\n".join(lines)

    def decompose(self, episode: Episode) -> list[Subgoal]:
        prompt = text_prompt(SYSTEM, self.prompt_text(episode.instruction))
        completion = self.backend.complete(prompt, self.generation, seed=self.generation.seed + episode.seed)
        self.last_text = completion.text
        subgoals = parse_subgoals(completion.text, self.vocabulary)[: self.max_subgoals]
        self.last_parse_failed = not subgoals
        if not subgoals:
            log.warning("%s: no subgoal could be parsed from the model's answer %r; following the "
                        "instruction as one subgoal", episode.episode_id, completion.text[:200])
            return [Subgoal("follow_instruction", text=episode.instruction)]
        return subgoals

    def close(self) -> None:
        if self._on_close is not None:
            self._on_close()
            self._on_close = None


#: Planners of this package whose chat backend the decomposer can share.
PLANNERS_WITH_BACKEND = frozenset({"qwen_vl", "openai"})


def make_vlm_decomposer(params: VLMDecomposerParams, context: BuildContext) -> VLMTaskDecomposer:
    """Factory of the ``vlm`` task decomposer.

    With ``backend: planner`` it shares the planner's model: both acquire the same backend
    from the pool, keyed by the planner's settings, whichever is built first.
    """
    vocabulary = context.vocabulary()
    if vocabulary is None:
        raise UserError("task_decomposer 'vlm' needs an environment to read its vocabulary from",
                        hint="name an environment in the recipe")
    if params.backend == "planner":
        planner_type = context.stage_types.get("planner")
        if planner_type not in PLANNERS_WITH_BACKEND or "planner" not in context.stage_params:
            raise UserError(
                f"task_decomposer vlm with backend=planner needs a qwen_vl or openai planner, "
                f"but the recipe's planner is {planner_type!r}",
                hint="set task_decomposer.params.backend=qwen_vl and task_decomposer.params.qwen_vl.model=..."
                " (or backend=openai with its openai settings)",
            )
        settings = backends.backend_settings(context.stage_params["planner"])
    else:
        settings = backends.backend_settings(params.qwen_vl if params.backend == "qwen_vl" else params.openai)
    backend = backends.acquire(settings)
    return VLMTaskDecomposer(
        backend, params.generation, vocabulary, params.max_subgoals, on_close=lambda: backends.release(settings)
    )
