"""The ``vlm`` task decomposer: the planner's model breaks an instruction into subgoals.

The model is asked for a numbered list of primitive steps (``1. navigate Apple``, ``2. pickup
Apple``, ``3. put Apple in Fridge``). ``clean``/``heat``/``cool`` steps are accepted and expanded
into primitives (:data:`MACROS`). When nothing can be parsed the episode gets one subgoal,
``follow_instruction``, whose text is the whole instruction, so the planner still runs.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Iterable, Sequence

from step_framework.errors import UserError
from step_framework.stages import BuildContext, StageBase
from step_framework.types import EpisodeSpec, Subgoal

from . import backends
from .backends import ChatBackend
from .params import GenerationParams, VLMDecomposerParams
from .parser import category_index, object_phrase
from .prompts import text_prompt

#: Verb spellings the decomposer accepts, and the subgoal action each means.
VERBS: dict[str, str] = {
    "navigate": "navigate", "navigate to": "navigate", "go to": "navigate", "walk to": "navigate",
    "find": "navigate", "goto": "navigate",
    "pickup": "pickup", "pick up": "pickup", "pick_up": "pickup", "take": "pickup", "grab": "pickup",
    "put": "put", "place": "put",
    "open": "open", "close": "close",
    "toggle_on": "toggle_on", "toggle on": "toggle_on", "turn on": "toggle_on", "switch on": "toggle_on",
    "toggle_off": "toggle_off", "toggle off": "toggle_off", "turn off": "toggle_off", "switch off": "toggle_off",
    "slice": "slice", "cut": "slice",
    "clean": "clean", "wash": "clean", "rinse": "clean",
    "heat": "heat", "warm": "heat", "cook": "heat",
    "cool": "cool", "chill": "cool",
}
_VERB = re.compile(
    r"^(?:" + "|".join(re.escape(v) for v in sorted(VERBS, key=len, reverse=True)) + r")\b", re.IGNORECASE
)
_ITEM = re.compile(r"^\s*(?:step\s*)?(?:\d+\s*[.):]|[-*•])\s*(.+?)\s*$", re.IGNORECASE)

log = logging.getLogger(__name__)

PRIMITIVES = ("navigate", "pickup", "put", "open", "close", "toggle_on", "toggle_off", "slice")


def _heat(obj: str) -> list[Subgoal]:
    m = "Microwave"
    return [
        Subgoal("navigate", m), Subgoal("open", m), Subgoal("put", obj, m), Subgoal("close", m),
        Subgoal("toggle_on", m), Subgoal("toggle_off", m), Subgoal("open", m), Subgoal("pickup", obj),
        Subgoal("close", m),
    ]


def _cool(obj: str) -> list[Subgoal]:
    f = "Fridge"
    return [
        Subgoal("navigate", f), Subgoal("open", f), Subgoal("put", obj, f), Subgoal("close", f),
        Subgoal("open", f), Subgoal("pickup", obj), Subgoal("close", f),
    ]


def _clean(obj: str) -> list[Subgoal]:
    return [
        Subgoal("navigate", "SinkBasin"), Subgoal("put", obj, "SinkBasin"), Subgoal("toggle_on", "Faucet"),
        Subgoal("toggle_off", "Faucet"), Subgoal("pickup", obj),
    ]


#: How clean/heat/cool expand into primitive subgoals (ALFRED's goal conditions: heated =
#: toggled on in a microwave, cooled = closed in a fridge, cleaned = faucet run over it in a sink).
MACROS: dict[str, Callable[[str], list[Subgoal]]] = {"heat": _heat, "cool": _cool, "clean": _clean}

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


def parse_subgoals(text: str, categories: Iterable[str] = ()) -> list[Subgoal]:
    """Subgoals from a numbered (or bulleted, or one-per-line) list; unparseable lines are skipped.

    Never raises; ``clean``/``heat``/``cool`` are expanded with :data:`MACROS`.
    """
    raw = text if isinstance(text, str) else str(text)
    index = category_index(categories)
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
        if action in MACROS:
            subgoals += MACROS[action](obj)
        elif action == "put":
            if receptacle is None:
                continue
            subgoals.append(Subgoal("put", obj, receptacle))
        else:
            subgoals.append(Subgoal(action, obj))
    return subgoals


class VLMTaskDecomposer(StageBase):
    """Asks a chat backend to decompose each episode's instruction.

    ``backend_provider`` returns the backend on first use: the planner's backend exists only
    once the planner is built, after this stage.
    """

    def __init__(
        self,
        backend_provider: Callable[[], ChatBackend],
        generation: GenerationParams,
        categories: Sequence[str] = (),
        max_subgoals: int = 32,
        on_close: Callable[[], None] | None = None,
    ) -> None:
        self._provider = backend_provider
        self._backend: ChatBackend | None = None
        self.generation = generation
        self.categories = tuple(categories)
        self.max_subgoals = max_subgoals
        self._on_close = on_close
        self.last_text = ""
        self.last_parse_failed = False

    @property
    def backend(self) -> ChatBackend:
        if self._backend is None:
            self._backend = self._provider()
        return self._backend

    def prompt_text(self, instruction: str) -> str:
        lines = [f"Instruction: {instruction}"]
        if self.categories:
            lines.append("Known object names: " + ", ".join(self.categories))
        lines.append("Steps:")
        return "\n".join(lines)

    def decompose(self, episode: EpisodeSpec) -> list[Subgoal]:
        prompt = text_prompt(SYSTEM, self.prompt_text(episode.instruction))
        completion = self.backend.complete(prompt, self.generation, seed=self.generation.seed + episode.seed)
        self.last_text = completion.text
        subgoals = parse_subgoals(completion.text, self.categories)[: self.max_subgoals]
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


#: Planners of this package whose chat backend the decomposer can borrow.
PLANNERS_WITH_BACKEND = frozenset({"qwen_vl", "openai"})


def _planner_backend(stages: dict[str, object]) -> Callable[[], ChatBackend]:
    def source() -> ChatBackend:
        planner = stages.get("planner")
        backend = getattr(planner, "backend", None)
        if backend is None or not hasattr(backend, "complete"):
            raise UserError(
                f"task_decomposer vlm with backend=planner needs a qwen_vl or openai planner, "
                f"but the planner is {type(planner).__name__}",
                hint="set task_decomposer.params.backend=qwen_vl and task_decomposer.params.qwen_vl.model=..."
                " (or backend=openai with its openai settings)",
            )
        return backend

    return source


def make_vlm_decomposer(params: VLMDecomposerParams, context: BuildContext) -> VLMTaskDecomposer:
    """Factory of the ``vlm`` task decomposer."""
    environment = context.stages.get("environment")
    categories: tuple[str, ...] = tuple(environment.categories()) if environment is not None else ()
    if params.backend == "planner":
        planner_type = context.stage_types.get("planner")
        if context.stage_types and planner_type not in PLANNERS_WITH_BACKEND:
            raise UserError(
                f"task_decomposer vlm with backend=planner needs a qwen_vl or openai planner, "
                f"but the recipe's planner is {planner_type!r}",
                hint="set task_decomposer.params.backend=qwen_vl and task_decomposer.params.qwen_vl.model=..."
                " (or backend=openai with its openai settings)",
            )
        return VLMTaskDecomposer(_planner_backend(context.stages), params.generation, categories, params.max_subgoals)
    settings = backends.backend_settings(params.qwen_vl if params.backend == "qwen_vl" else params.openai)
    backend = backends.acquire(settings)
    return VLMTaskDecomposer(
        lambda: backend, params.generation, categories, params.max_subgoals,
        on_close=lambda: backends.release(settings),
    )
