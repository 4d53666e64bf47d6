"""From a parsed task to primitive subgoals (navigate, pickup, put, open, close, toggle, slice).

clean/heat/cool are expanded here, ALFRED's way: heat = put it in the microwave, close, turn it
on and off, open, take it out, close; cool = put it in the fridge, close, open, take it out,
close; clean = put it in the sink, turn the faucet on and off, take it out. Putting into an
openable receptacle opens it first and closes it afterwards.
"""

from __future__ import annotations

from step_framework.types import Subgoal

from .language import COOLER, DEFAULT_KNIFE, FAUCET, HEATER, WASHER, TaskParse, split_camel

#: Receptacles that must be opened before something is put in (ALFRED's openable receptacles).
OPENABLE_RECEPTACLES: frozenset[str] = frozenset({"Fridge", "Cabinet", "Drawer", "Microwave", "Safe"})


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


def place(obj: str, recep: str, walk: bool = True) -> list[Subgoal]:
    steps = [_sg("navigate", recep)] if walk else []
    if recep in OPENABLE_RECEPTACLES:
        return steps + [_sg("open", recep), _sg("put", obj, recep), _sg("close", recep)]
    return steps + [_sg("put", obj, recep)]


def heat(obj: str) -> list[Subgoal]:
    m = HEATER
    return [_sg("navigate", m), _sg("open", m), _sg("put", obj, m), _sg("close", m), _sg("toggle_on", m),
            _sg("toggle_off", m), _sg("open", m), _sg("pickup", obj), _sg("close", m)]


def cool(obj: str) -> list[Subgoal]:
    f = COOLER
    return [_sg("navigate", f), _sg("open", f), _sg("put", obj, f), _sg("close", f), _sg("open", f),
            _sg("pickup", obj), _sg("close", f)]


def clean(obj: str) -> list[Subgoal]:
    return [_sg("navigate", WASHER), _sg("put", obj, WASHER), _sg("toggle_on", FAUCET), _sg("toggle_off", FAUCET),
            _sg("pickup", obj)]


def slice_first(obj: str, knife: str = DEFAULT_KNIFE) -> list[Subgoal]:
    """Fetch a knife, slice ``obj``, put the knife down where ``obj`` lies, pick a slice up.

    Where the object lies is not in the instruction: the knife's ``put`` has no receptacle and
    the planner puts it on whatever surface it faces.
    """
    return pick(knife) + [_sg("navigate", obj), _sg("slice", obj), _sg("put", knife, None), _sg("pickup", obj)]


def expand(task: TaskParse) -> list[Subgoal]:
    """Primitive subgoals for ``task`` (an empty list when it lacks its object)."""
    if task.obj is None:
        return []
    obj = task.obj
    if task.task_type == "objectnav":
        return [_sg("navigate", obj)]
    if task.task_type == "single_action" and task.action:
        return [_sg("navigate", obj), _sg(task.action, obj)]
    steps = slice_first(obj) if task.sliced else pick(obj)
    tt = task.task_type
    if tt == "look_at_obj_in_light":
        return steps + [_sg("navigate", task.lamp), _sg("toggle_on", task.lamp)]
    if tt == "pick_heat_then_place_in_recep":
        steps += heat(obj)
    elif tt == "pick_cool_then_place_in_recep":
        steps += cool(obj)
    elif tt == "pick_clean_then_place_in_recep":
        steps += clean(obj)
    if tt == "pick_and_place_with_movable_recep" and task.mrecep:
        return steps + place(obj, task.mrecep) + [_sg("pickup", task.mrecep)] + place(task.mrecep, task.recep or "")
    if task.recep is None:
        return steps
    if tt == "pick_two_obj_and_place":
        return steps + place(obj, task.recep) + pick(obj) + place(obj, task.recep)
    return steps + place(obj, task.recep)
