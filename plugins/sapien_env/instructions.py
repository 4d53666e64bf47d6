"""Templated natural-language instructions: goal and step-by-step forms, with synonyms.

Importable without SAPIEN. Every category has one or more phrases (``SYNONYMS``, the first is
canonical); ``PHRASES`` maps each phrase back to its category (phrases are unique, so a parser
can match the longest phrase first). Goal templates use the slots ``{obj}`` / ``{a_obj}`` /
``{objs}`` (the object: bare, with an article, plural), ``{recep}`` and ``{prep}`` (the final
receptacle and "in"/"on"), ``{mrecep}`` / ``{a_mrecep}`` (movable receptacle) and ``{lamp}``.
Sliced tasks prefix the object phrase with one of ``SLICED_WORDS``.
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence

from .phrases import PHRASES, SYNONYMS, plural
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


def phrase(category: str, rng: random.Random | None = None) -> str:
    """A phrase for ``category`` (the canonical one without ``rng``)."""
    options = SYNONYMS[category]
    return options[0] if rng is None else rng.choice(options)


def prep(receptacle: str) -> str:
    """"in" or "on" for ``receptacle``."""
    return "in" if receptacle in CONTAINERS else "on"


def article(words: str) -> str:
    return ("an " if words[:1] in "aeiou" else "a ") + words


def goal_instruction(task_type: str, slots: Mapping[str, str | bool], rng: random.Random) -> tuple[str, int]:
    """The goal sentence for ``task_type`` and the template index used.

    ``slots`` holds categories: ``obj`` and optionally ``recep``, ``mrecep``, ``lamp``, and
    ``sliced`` (bool).
    """
    templates = GOAL_TEMPLATES[task_type]
    index = rng.randrange(len(templates))
    obj = phrase(str(slots["obj"]), rng)
    if slots.get("sliced"):
        obj = f"{rng.choice(SLICED_WORDS)} {obj}"
    values = {"obj": obj, "a_obj": article(obj), "objs": plural(obj)}
    if slots.get("recep"):
        recep = str(slots["recep"])
        values.update(recep=phrase(recep, rng), prep=prep(recep))
    if slots.get("mrecep"):
        mrecep = phrase(str(slots["mrecep"]), rng)
        values.update(mrecep=mrecep, a_mrecep=article(mrecep))
    if slots.get("lamp"):
        values["lamp"] = phrase(str(slots["lamp"]), rng)
    return templates[index].format(**values), index


def step_instruction(action: str, target: str | None, receptacle: str | None, rng: random.Random) -> str:
    """One step-by-step sentence for a primitive subgoal."""
    template = rng.choice(STEP_TEMPLATES[action])
    return template.format(
        target=phrase(target, rng) if target else "",
        receptacle=phrase(receptacle, rng) if receptacle else "",
        prep=prep(receptacle) if receptacle else "",
    )


def step_instructions(subgoals: Sequence[tuple[str, str | None, str | None]], rng: random.Random) -> list[str]:
    """Sentences for (action, target, receptacle) subgoals, in order."""
    return [step_instruction(a, t, r, rng) for a, t, r in subgoals]


assert set(SYNONYMS) == set(CATEGORIES), "every category needs a phrase"
