"""Templated natural-language instructions: goal and step-by-step forms, with synonyms.

Importable without SAPIEN. Every category has one or more phrases (``SYNONYMS``, the first is
canonical); ``PHRASES`` maps each phrase back to its category (phrases are unique, so a parser
can match the longest phrase first). Goal templates use the slots ``{obj}`` / ``{a_obj}`` /
``{objs}`` (the object: bare, with an article, plural), ``{recep}`` and ``{prep}`` (the final
receptacle and "in"/"on"), ``{mrecep}`` / ``{a_mrecep}`` (movable receptacle) and ``{lamp}``.
Sliced tasks prefix the object phrase with one of ``SLICED_WORDS``.

A share of the phrasings is reserved for the unseen splits (``RESERVED_TEMPLATES`` here,
``RESERVED_PHRASES`` in :mod:`.phrases`): with ``allow_reserved=False`` (train, valid_seen,
test_seen) the generators draw only from the rest, so a learned decomposer or planner meets
wording on valid_unseen and test_unseen that it never trained on. With ``allow_reserved=True``
the draws are exactly those of the full tables.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Iterator, Mapping, Sequence

from .phrases import PHRASES, SYNONYMS, plural, synonyms
from .vocabulary import CATEGORIES

#: Receptacles one puts things *in* (the rest take *on*).
CONTAINERS: frozenset[str] = frozenset(
    {"Fridge", "Cabinet", "Drawer", "Microwave", "Sink", "GarbageCan", "Bathtub", "Bowl", "Pot", "Pan",
     "Mug", "Cup", "Box", "Toaster"}
)
SLICED_WORDS: tuple[str, ...] = ("sliced", "slice of", "piece of")


GOAL_TEMPLATES: dict[str, tuple[str, ...]] = {
    "pick_and_place_simple": (
        "Put {a_obj} {prep} the {recep}.",
        "Place {a_obj} {prep} the {recep}.",
        "Move {a_obj} to the {recep}.",
        "Take {a_obj} and put it {prep} the {recep}.",
        "Pick up {a_obj} and set it {prep} the {recep}.",
    ),
    "pick_two_obj_and_place": (
        "Put two {objs} {prep} the {recep}.",
        "Place two {objs} {prep} the {recep}.",
        "Move two {objs} to the {recep}.",
        "Take two {objs} and put them {prep} the {recep}.",
    ),
    "look_at_obj_in_light": (
        "Examine {a_obj} under the {lamp}.",
        "Look at {a_obj} in the light of the {lamp}.",
        "Pick up {a_obj} and turn on the {lamp}.",
        "Hold {a_obj} while switching on the {lamp}.",
        "Inspect {a_obj} by the light of the {lamp}.",
    ),
    "pick_clean_then_place_in_recep": (
        "Put a clean {obj} {prep} the {recep}.",
        "Rinse {a_obj} and put it {prep} the {recep}.",
        "Wash {a_obj} in the sink, then place it {prep} the {recep}.",
        "Clean {a_obj} and set it {prep} the {recep}.",
    ),
    "pick_heat_then_place_in_recep": (
        "Put a heated {obj} {prep} the {recep}.",
        "Heat {a_obj} in the microwave and put it {prep} the {recep}.",
        "Warm up {a_obj}, then place it {prep} the {recep}.",
        "Put a hot {obj} {prep} the {recep}.",
        "Microwave {a_obj} and set it {prep} the {recep}.",
    ),
    "pick_cool_then_place_in_recep": (
        "Put a cold {obj} {prep} the {recep}.",
        "Chill {a_obj} in the fridge and put it {prep} the {recep}.",
        "Cool {a_obj}, then place it {prep} the {recep}.",
        "Put a chilled {obj} {prep} the {recep}.",
    ),
    "pick_and_place_with_movable_recep": (
        "Put {a_obj} in {a_mrecep} and place it {prep} the {recep}.",
        "Move {a_mrecep} with {a_obj} in it to the {recep}.",
        "Place {a_mrecep} containing {a_obj} {prep} the {recep}.",
        "Put {a_obj} into {a_mrecep}, then put the {mrecep} {prep} the {recep}.",
    ),
    "objectnav": (
        "Find {a_obj}.",
        "Go to the {obj}.",
        "Navigate to {a_obj}.",
        "Locate {a_obj} and stop near it.",
        "Walk over to the {obj}.",
        "Search for {a_obj}.",
    ),
}

#: Step-by-step templates per primitive subgoal action ({target}, {receptacle}, {prep}).
STEP_TEMPLATES: dict[str, tuple[str, ...]] = {
    "navigate": (
        "Go to the {target}.",
        "Walk to the {target}.",
        "Head over to the {target}.",
        "Move to the {target}.",
        "Turn and walk to the {target}.",
    ),
    "pickup": ("Pick up the {target}.", "Take the {target}.", "Grab the {target}."),
    "put": (
        "Put the {target} {prep} the {receptacle}.",
        "Place the {target} {prep} the {receptacle}.",
        "Set the {target} down {prep} the {receptacle}.",
    ),
    "open": ("Open the {target}.", "Pull open the {target}."),
    "close": ("Close the {target}.", "Shut the {target}."),
    "toggle_on": ("Turn on the {target}.", "Switch on the {target}."),
    "toggle_off": ("Turn off the {target}.", "Switch off the {target}."),
    "slice": ("Slice the {target}.", "Cut the {target}."),
}

TASK_TYPES: tuple[str, ...] = tuple(GOAL_TEMPLATES)

#: Templates kept for the unseen splits: the last goal template of every task type and the last
#: step template of every action, where there are two or more.
RESERVED_TEMPLATES: frozenset[str] = frozenset(
    options[-1] for options in (*GOAL_TEMPLATES.values(), *STEP_TEMPLATES.values()) if len(options) >= 2
)


def phrase(category: str, rng: random.Random | None = None, allow_reserved: bool = True) -> str:
    """A phrase for ``category`` (the canonical one without ``rng``)."""
    options = synonyms(category, allow_reserved)
    return options[0] if rng is None else rng.choice(options)


def prep(receptacle: str) -> str:
    """"in" or "on" for ``receptacle``."""
    return "in" if receptacle in CONTAINERS else "on"


def article(words: str) -> str:
    return ("an " if words[:1] in "aeiou" else "a ") + words


def template_choices(options: Sequence[str], allow_reserved: bool = True) -> list[int]:
    """Indices of the templates in ``options`` one may draw (all, or those not reserved)."""
    return [i for i, t in enumerate(options) if allow_reserved or t not in RESERVED_TEMPLATES]


def render_goal(template: str, slots: Mapping[str, str | bool], phrases: Mapping[str, str]) -> str:
    """``template`` filled with the chosen ``phrases`` of the slots (``obj`` already carries its
    slice word, if any)."""
    obj = phrases["obj"]
    values = {"obj": obj, "a_obj": article(obj), "objs": plural(obj)}
    if slots.get("recep"):
        values.update(recep=phrases["recep"], prep=prep(str(slots["recep"])))
    if slots.get("mrecep"):
        values.update(mrecep=phrases["mrecep"], a_mrecep=article(phrases["mrecep"]))
    if slots.get("lamp"):
        values["lamp"] = phrases["lamp"]
    return template.format(**values)


def goal_instruction(task_type: str, slots: Mapping[str, str | bool], rng: random.Random,
                     allow_reserved: bool = True) -> tuple[str, int]:
    """The goal sentence for ``task_type`` and the template index used (in ``GOAL_TEMPLATES``).

    ``slots`` holds categories: ``obj`` and optionally ``recep``, ``mrecep``, ``lamp``, and
    ``sliced`` (bool). Without ``allow_reserved`` no reserved template or phrase is drawn.
    """
    allowed = template_choices(GOAL_TEMPLATES[task_type], allow_reserved)
    index = allowed[rng.randrange(len(allowed))]
    obj = phrase(str(slots["obj"]), rng, allow_reserved)
    if slots.get("sliced"):
        obj = f"{rng.choice(SLICED_WORDS)} {obj}"
    chosen = {"obj": obj}
    for slot in ("recep", "mrecep", "lamp"):  # the order of the draws
        if slots.get(slot):
            chosen[slot] = phrase(str(slots[slot]), rng, allow_reserved)
    return render_goal(GOAL_TEMPLATES[task_type][index], slots, chosen), index


def render_step(template: str, receptacle: str | None, target_phrase: str, receptacle_phrase: str) -> str:
    """A step template filled with the chosen phrases of its target and receptacle (``receptacle``,
    a category, picks "in" or "on")."""
    return template.format(target=target_phrase, receptacle=receptacle_phrase,
                           prep=prep(receptacle) if receptacle else "")


def step_instruction(action: str, target: str | None, receptacle: str | None, rng: random.Random,
                     allow_reserved: bool = True) -> str:
    """One step-by-step sentence for a primitive subgoal (no reserved phrasing without
    ``allow_reserved``)."""
    options = STEP_TEMPLATES[action]
    template = options[rng.choice(template_choices(options, allow_reserved))]
    return render_step(template, receptacle,
                       phrase(target, rng, allow_reserved) if target else "",
                       phrase(receptacle, rng, allow_reserved) if receptacle else "")


def step_instructions(subgoals: Sequence[tuple[str, str | None, str | None]], rng: random.Random,
                      allow_reserved: bool = True) -> list[str]:
    """Sentences for (action, target, receptacle) subgoals, in order."""
    return [step_instruction(a, t, r, rng, allow_reserved) for a, t, r in subgoals]


def goal_sentences(task_type: str, slots: Mapping[str, str | bool], allow_reserved: bool = True) -> Iterator[tuple[str, int]]:
    """Every (goal sentence, template index) :func:`goal_instruction` can give for ``slots``."""
    obj = synonyms(str(slots["obj"]), allow_reserved)
    choices = {"obj": [f"{w} {o}" for w in SLICED_WORDS for o in obj] if slots.get("sliced") else list(obj)}
    for slot in ("recep", "mrecep", "lamp"):
        if slots.get(slot):
            choices[slot] = list(synonyms(str(slots[slot]), allow_reserved))
    for index in template_choices(GOAL_TEMPLATES[task_type], allow_reserved):
        for combo in itertools.product(*choices.values()):
            yield render_goal(GOAL_TEMPLATES[task_type][index], slots, dict(zip(choices, combo))), index


def step_sentences(action: str, target: str | None, receptacle: str | None, allow_reserved: bool = True) -> set[str]:
    """Every sentence :func:`step_instruction` can give for one subgoal."""
    targets = synonyms(target, allow_reserved) if target else ("",)
    receptacles = synonyms(receptacle, allow_reserved) if receptacle else ("",)
    options = STEP_TEMPLATES[action]
    return {render_step(options[i], receptacle, t, r)
            for i in template_choices(options, allow_reserved) for t in targets for r in receptacles}


assert set(SYNONYMS) == set(CATEGORIES), "every category needs a phrase"
assert len(RESERVED_TEMPLATES) == sum(len(v) >= 2 for v in (*GOAL_TEMPLATES.values(), *STEP_TEMPLATES.values())), \
    "templates must be unique"
