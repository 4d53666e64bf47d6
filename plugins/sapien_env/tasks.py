"""Task generation (the 7 ALFRED task types and ObjectNav) and their goal conditions.

A task binds categories (``obj``, ``recep``, ``mrecep``, ``lamp``, ``sliced``) and the
expert's instances; its subgoals are the primitive actions of the brief (navigate, pickup, put,
open, close, toggle_on, toggle_off, slice) with one target instance each. Goal conditions are
counted per category as ALFRED does (any instance of the category satisfies them).
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

from .instructions import goal_instruction, step_instructions
from .vocabulary import (
    CLEANABLE,
    COOLABLE,
    HEATABLE,
    INFO,
    LAMPS,
    MOVABLE_RECEPTACLES,
    OBJECT_RECEPTACLES,
    OPENABLE,
    SLICEABLE,
    SLICERS,
)
from .world import World

ALFRED_TASK_TYPES: tuple[str, ...] = (
    "pick_and_place_simple",
    "pick_two_obj_and_place",
    "look_at_obj_in_light",
    "pick_clean_then_place_in_recep",
    "pick_heat_then_place_in_recep",
    "pick_cool_then_place_in_recep",
    "pick_and_place_with_movable_recep",
)
TASK_TYPES: tuple[str, ...] = ALFRED_TASK_TYPES + ("objectnav",)
OBJECTNAV_SUCCESS_M = 1.0


@dataclass
class Task:
    """A generated task: its slots, subgoals (action, target, receptacle) and their instances."""

    task_type: str
    slots: dict[str, Any]
    subgoals: list[tuple[str, str | None, str | None]] = field(default_factory=list)
    subgoal_ids: list[int] = field(default_factory=list)

    def add(self, action: str, target_iid: int, world: World, receptacle_iid: int | None = None) -> None:
        target = world.inst(target_iid).category
        receptacle = world.inst(receptacle_iid).category if receptacle_iid is not None else None
        self.subgoals.append((action, target, receptacle))
        self.subgoal_ids.append(receptacle_iid if action == "put" and receptacle_iid is not None else target_iid)

    def to_info(self) -> dict[str, Any]:
        return {"slots": dict(self.slots), "subgoal_ids": list(self.subgoal_ids)}


class TaskGenerator:
    """Samples feasible tasks of a scene."""

    def __init__(self, world: World, rng: random.Random) -> None:
        self.world = world
        self.rng = rng
        self.objects = sorted(world.objects)
        self.furniture = sorted(i.iid for i in world.layout.instances.values()
                                if INFO[i.category].receptacle and i.iid not in world.objects and i.model.slots)

    # -- building blocks -----------------------------------------------------------------

    def _openable_holder(self, obj: int) -> int | None:
        parent = self.world.receptacle_of(obj)
        while parent is not None:
            if self.world.inst(parent).category in OPENABLE:
                return parent
            parent = self.world.receptacle_of(parent)
        return None

    def fetch(self, task: Task, obj: int) -> None:
        holder = self._openable_holder(obj)
        if holder is None:
            task.add("navigate", obj, self.world)
            task.add("pickup", obj, self.world)
        else:
            task.add("navigate", holder, self.world)
            task.add("open", holder, self.world)
            task.add("pickup", obj, self.world)
            task.add("close", holder, self.world)

    def deliver(self, task: Task, obj: int, receptacle: int, navigate: bool = True) -> None:
        openable = self.world.inst(receptacle).category in OPENABLE
        if navigate:
            task.add("navigate", receptacle, self.world)
        if openable:
            task.add("open", receptacle, self.world)
        task.add("put", obj, self.world, receptacle)
        if openable:
            task.add("close", receptacle, self.world)

    def _destination(self, obj: int, exclude: set[str] = frozenset(), need: int = 1) -> int | None:
        category = self.world.inst(obj).category
        current = self.world.receptacle_of(obj)
        current_cat = self.world.inst(current).category if current is not None else None
        options = [r for r in self.furniture
                   if self.world.inst(r).category in OBJECT_RECEPTACLES[category]
                   and self.world.inst(r).category not in exclude and self.world.inst(r).category != current_cat
                   and self.world.inst(r).category not in MOVABLE_RECEPTACLES
                   and len(self.world.free_slots(r, obj)) >= need]
        return self.rng.choice(options) if options else None

    def _knife(self) -> int | None:
        knives = [o for o in self.objects if self.world.inst(o).category in SLICERS]
        return self.rng.choice(knives) if knives else None

    def _maybe_slice(self, task: Task, obj: int) -> bool:
        """Prefix the knife-and-slice subgoals; True if the task is a sliced variant."""
        if self.world.inst(obj).category not in SLICEABLE or self.rng.random() > 0.35:
            return False
        if self._openable_holder(obj) is not None:
            return False
        knife = self._knife()
        surface = self.world.receptacle_of(obj)
        while surface is not None and self.world.inst(surface).category in MOVABLE_RECEPTACLES:
            surface = self.world.receptacle_of(surface)
        if knife is None or surface is None or len(self.world.free_slots(surface, knife)) < 1:
            return False
        self.fetch(task, knife)
        task.add("navigate", obj, self.world)
        task.add("slice", obj, self.world)
        task.add("put", knife, self.world, surface)
        task.add("pickup", obj, self.world)
        task.slots["sliced"] = True
        return True

    def _pick(self, categories: frozenset[str] | None = None) -> int | None:
        options = [o for o in self.objects if categories is None or self.world.inst(o).category in categories]
        return self.rng.choice(options) if options else None

    def _all_of(self, category: str) -> list[int]:
        return sorted(i.iid for i in self.world.layout.instances.values() if i.category == category)

    # -- task types ----------------------------------------------------------------------

    def generate(self, task_type: str, tries: int = 12) -> Task | None:
        """A feasible task of ``task_type`` (each try draws new objects), or None."""
        make = getattr(self, "_" + task_type)
        for _ in range(tries):
            task = make()
            if task is not None:
                return task
        return None

    def _start(self, task_type: str, obj: int, **slots: Any) -> Task:
        return Task(task_type, {"obj": self.world.inst(obj).category, "sliced": False, **slots})

    def _fetch_maybe_sliced(self, task: Task, obj: int) -> None:
        if not self._maybe_slice(task, obj):
            self.fetch(task, obj)

    def _pick_and_place_simple(self) -> Task | None:
        obj = self._pick()
        if obj is None:
            return None
        dest = self._destination(obj)
        if dest is None:
            return None
        task = self._start("pick_and_place_simple", obj, recep=self.world.inst(dest).category)
        self._fetch_maybe_sliced(task, obj)
        self.deliver(task, obj, dest)
        return task

    def _pick_two_obj_and_place(self) -> Task | None:
        by_cat: dict[str, list[int]] = {}
        for o in self.objects:
            by_cat.setdefault(self.world.inst(o).category, []).append(o)
        pairs = sorted(c for c, v in by_cat.items() if len(v) >= 2)
        if not pairs:
            return None
        first, second = self.rng.sample(by_cat[self.rng.choice(pairs)], 2)
        dest = self._destination(first, need=2)
        if dest is None:
            return None
        task = self._start("pick_two_obj_and_place", first, recep=self.world.inst(dest).category)
        for obj in (first, second):
            self.fetch(task, obj)
            self.deliver(task, obj, dest)
        return task

    def _look_at_obj_in_light(self) -> Task | None:
        lamps = [i.iid for i in self.world.layout.instances.values() if i.category in LAMPS]
        obj = self._pick()
        if not lamps or obj is None:
            return None
        lamp = self.rng.choice(sorted(lamps))
        task = self._start("look_at_obj_in_light", obj, lamp=self.world.inst(lamp).category)
        self.fetch(task, obj)
        task.add("navigate", lamp, self.world)
        task.add("toggle_on", lamp, self.world)
        return task

    def _state_change(self, task_type: str, objects: frozenset[str], station_cat: str) -> Task | None:
        stations = self._all_of(station_cat)
        obj = self._pick(objects)
        if not stations or obj is None:
            return None
        station = self.rng.choice(stations)
        if len(self.world.free_slots(station, obj)) < 1:
            return None
        dest = self._destination(obj, exclude={station_cat})
        if dest is None:
            return None
        task = self._start(task_type, obj, recep=self.world.inst(dest).category)
        self._fetch_maybe_sliced(task, obj)
        w = self.world
        task.add("navigate", station, w)
        if station_cat == "Sink":
            faucet = next((i.iid for i in w.layout.instances.values() if i.faucet_of == station), None)
            if faucet is None:
                return None
            task.add("put", obj, w, station)
            task.add("toggle_on", faucet, w)
            task.add("toggle_off", faucet, w)
            task.add("pickup", obj, w)
        elif station_cat == "Microwave":
            task.add("open", station, w)
            task.add("put", obj, w, station)
            task.add("close", station, w)
            task.add("toggle_on", station, w)
            task.add("toggle_off", station, w)
            task.add("open", station, w)
            task.add("pickup", obj, w)
            task.add("close", station, w)
        else:  # Fridge
            task.add("open", station, w)
            task.add("put", obj, w, station)
            task.add("close", station, w)
            task.add("open", station, w)
            task.add("pickup", obj, w)
            task.add("close", station, w)
        self.deliver(task, obj, dest)
        return task

    def _pick_clean_then_place_in_recep(self) -> Task | None:
        return self._state_change("pick_clean_then_place_in_recep", CLEANABLE, "Sink")

    def _pick_heat_then_place_in_recep(self) -> Task | None:
        return self._state_change("pick_heat_then_place_in_recep", HEATABLE, "Microwave")

    def _pick_cool_then_place_in_recep(self) -> Task | None:
        return self._state_change("pick_cool_then_place_in_recep", COOLABLE, "Fridge")

    def _pick_and_place_with_movable_recep(self) -> Task | None:
        w = self.world
        containers = [o for o in self.objects if w.inst(o).category in MOVABLE_RECEPTACLES
                      and self._openable_holder(o) is None and w.receptacle_of(o) in self.furniture]
        if not containers:
            return None
        container = self.rng.choice(containers)
        mcat = w.inst(container).category
        objs = [o for o in self.objects if o != container and mcat in OBJECT_RECEPTACLES[w.inst(o).category]
                and w.receptacle_of(o) != container and w.inst(o).category not in MOVABLE_RECEPTACLES
                and len(w.free_slots(container, o)) >= 1]
        if not objs:
            return None
        obj = self.rng.choice(objs)
        dest = self._destination(container)
        if dest is None:
            return None
        task = self._start("pick_and_place_with_movable_recep", obj, mrecep=mcat, recep=w.inst(dest).category)
        self._fetch_maybe_sliced(task, obj)
        task.add("navigate", container, w)
        task.add("put", obj, w, container)
        task.add("pickup", container, w)
        self.deliver(task, container, dest)
        return task

    def _objectnav(self) -> Task | None:
        w = self.world
        options = sorted({i.category for i in w.layout.instances.values()
                          if INFO[i.category].kind in ("object", "receptacle", "fixture")
                          and not (i.iid in w.objects and w.enclosed(i.iid))})
        if not options:
            return None
        category = self.rng.choice(options)
        task = Task("objectnav", {"obj": category, "sliced": False})
        target = min(i.iid for i in w.layout.instances.values() if i.category == category)
        task.add("navigate", target, w)
        return task


def instruction_texts(task: Task, rng: random.Random, allow_reserved: bool = True) -> tuple[str, list[str], int]:
    """Goal sentence, step-by-step sentences and the goal template index (reserved phrasings only
    with ``allow_reserved``: the unseen splits)."""
    goal, index = goal_instruction(task.task_type, task.slots, rng, allow_reserved)
    return goal, step_instructions(task.subgoals, rng, allow_reserved), index


# --------------------------------------------------------------------------- goal conditions


def _of(world: World, category: str, sliced: bool) -> list[int]:
    return [o for o in world.objects if world.inst(o).category == category and (not sliced or o in world.sliced)]


def _in(world: World, obj: int, category: str) -> bool:
    parent = world.receptacle_of(obj)
    return parent is not None and world.inst(parent).category == category


def condition_names(task_type: str, slots: dict[str, Any]) -> list[str]:
    """Human-readable goal conditions of a task, in the order :func:`goal_conditions` counts them."""
    obj, recep = slots.get("obj"), slots.get("recep")
    names = [f"a {obj} is sliced"] if slots.get("sliced") else []
    state = {"pick_clean_then_place_in_recep": "clean", "pick_heat_then_place_in_recep": "hot",
             "pick_cool_then_place_in_recep": "cold"}.get(task_type)
    if task_type == "objectnav":
        return [f"stopped within {OBJECTNAV_SUCCESS_M:.1f} m of a visible {obj}"]
    if task_type == "pick_and_place_simple":
        return names + [f"a {obj} in/on a {recep}"]
    if task_type == "pick_two_obj_and_place":
        return names + [f"a {obj} in/on a {recep}", f"a second {obj} in/on a {recep}"]
    if task_type == "look_at_obj_in_light":
        return names + [f"a {obj} is held", f"a {slots.get('lamp')} is on"]
    if state is not None:
        return names + [f"a {obj} in/on a {recep}", f"a {obj} is {state}", f"a {state} {obj} in/on a {recep}"]
    mrecep = slots.get("mrecep")
    return names + [f"a {obj} in a {mrecep}", f"a {mrecep} in/on a {recep}", f"a {obj} in a {mrecep} in/on a {recep}"]


def objectnav_reached(world: World, category: str) -> bool:
    """Whether an instance of ``category`` is within ``OBJECTNAV_SUCCESS_M`` (floor distance) and
    visible in the current frame (``world.is_visible``: at least ``min_visible_pixels`` pixels)."""
    return any(world.floor_distance_to(i.iid) <= OBJECTNAV_SUCCESS_M and world.is_visible(i.iid)
               for i in world.layout.instances.values() if i.category == category)


def goal_conditions(world: World, task_type: str, slots: dict[str, Any], stopped: bool = True) -> tuple[int, int]:
    """(conditions met, conditions total), ALFRED's counts.

    ObjectNav's one condition is met only when the agent ``stopped`` where
    :func:`objectnav_reached` holds (AI2-THOR/Habitat: an episode that runs out of steps next to
    the target fails). The default, True, asks "would a stop here succeed?", which is what the
    split builder checks before and after the expert. ALFRED types ignore ``stopped``."""
    obj, sliced = slots.get("obj"), bool(slots.get("sliced"))
    if task_type == "objectnav":
        return int(stopped and objectnav_reached(world, obj)), 1
    met, total = 0, 0
    if sliced:
        total += 1
        met += int(any(o in world.sliced for o in world.objects if world.inst(o).category == obj))
    targets = _of(world, obj, sliced)
    recep = slots.get("recep")
    if task_type == "pick_and_place_simple":
        total += 1
        met += int(any(_in(world, o, recep) for o in targets))
    elif task_type == "pick_two_obj_and_place":
        total += 2
        met += min(2, sum(_in(world, o, recep) for o in targets))
    elif task_type == "look_at_obj_in_light":
        total += 2
        met += int(world.held is not None and world.held in targets)
        met += int(any(on for iid, on in world.is_on.items() if world.inst(iid).category == slots.get("lamp")))
    elif task_type in ("pick_clean_then_place_in_recep", "pick_heat_then_place_in_recep", "pick_cool_then_place_in_recep"):
        state = {"pick_clean_then_place_in_recep": world.clean, "pick_heat_then_place_in_recep": world.hot,
                 "pick_cool_then_place_in_recep": world.cold}[task_type]
        placed = [o for o in targets if _in(world, o, recep)]
        changed = [o for o in targets if o in state]
        total += 3
        met += int(bool(placed)) + int(bool(changed)) + int(any(o in state for o in placed))
    elif task_type == "pick_and_place_with_movable_recep":
        mrecep = slots.get("mrecep")
        containers = [o for o in world.objects if world.inst(o).category == mrecep]
        in_container = [o for o in targets if _in(world, o, mrecep)]
        placed_containers = [c for c in containers if _in(world, c, recep)]
        total += 3
        met += int(bool(in_container)) + int(bool(placed_containers))
        met += int(any(world.receptacle_of(o) in placed_containers for o in in_container))
    else:
        raise ValueError(f"unknown task type {task_type!r}")
    return met, total
