"""From a parsed task to primitive subgoals (navigate, pickup, put, open, close, toggle, slice).

clean/heat/cool/slice are expanded the environment's way (its vocabulary's expansions), each
step worded for people. Putting into an openable receptacle opens it first and closes it
afterwards.
"""

from __future__ import annotations

from step_framework.types import Subgoal
from step_framework.vocabulary import Vocabulary

from .language import TaskParse, split_camel


def _sg(action: str, target: str | None, receptacle: str | None = None) -> Subgoal:
    template = {
        "navigate": "go to the {t}",
        "pickup": "pick up the {t}",
        "put": "put the {t} in/on the {r}" if receptacle else "put the {t} down",
        "open": "open the {t}",
        "close": "close the {t}",
        "toggle_on": "turn on the {t}",
        "toggle_off": "turn off the {t}",
        "slice": "slice the {t}",
    }[action]
    text = template.format(t=split_camel(target or ""), r=split_camel(receptacle or ""))
    return Subgoal(action, target, receptacle, text)


def pick(obj: str) -> list[Subgoal]:
    return [_sg("navigate", obj), _sg("pickup", obj)]


def place(vocabulary: Vocabulary, obj: str, recep: str, walk: bool = True) -> list[Subgoal]:
    steps = [_sg("navigate", recep)] if walk else []
    if recep in vocabulary.openable:
        return steps + [_sg("open", recep), _sg("put", obj, recep), _sg("close", recep)]
    return steps + [_sg("put", obj, recep)]


def macro(vocabulary: Vocabulary, action: str, obj: str) -> list[Subgoal]:
    """The environment's expansion of ``action`` (heat, cool, clean, slice) for ``obj``, worded."""
    return [_sg(s.action, s.target, s.receptacle) for s in vocabulary.expand(action, obj)]


def expand(task: TaskParse, vocabulary: Vocabulary) -> list[Subgoal]:
    """Primitive subgoals for ``task`` (an empty list when it lacks its object)."""
    if task.obj is None:
        return []
    obj = task.obj
    if task.task_type == "objectnav":
        return [_sg("navigate", obj)]
    if task.task_type == "single_action" and task.action:
        return [_sg("navigate", obj), _sg(task.action, obj)]
    steps = macro(vocabulary, "slice", obj) if task.sliced else pick(obj)
    tt = task.task_type
    if tt == "look_at_obj_in_light":
        return steps + [_sg("navigate", task.lamp), _sg("toggle_on", task.lamp)]
    if tt == "pick_heat_then_place_in_recep":
        steps += macro(vocabulary, "heat", obj)
    elif tt == "pick_cool_then_place_in_recep":
        steps += macro(vocabulary, "cool", obj)
    elif tt == "pick_clean_then_place_in_recep":
        steps += macro(vocabulary, "clean", obj)
    if tt == "pick_and_place_with_movable_recep" and task.mrecep:
        return (steps + place(vocabulary, obj, task.mrecep) + [_sg("pickup", task.mrecep)]
                + place(vocabulary, task.mrecep, task.recep or ""))
    if task.recep is None:
        return steps
    if tt == "pick_two_obj_and_place":
        return steps + place(vocabulary, obj, task.recep) + pick(obj) + place(vocabulary, obj, task.recep)
    return steps + place(vocabulary, obj, task.recep)
