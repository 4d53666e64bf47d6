"""The expert's advice from any state: what it would do now for a given subgoal.

:class:`Advisor` is the privileged expert asked, at any moment of an episode another policy is
driving, what it would do for the subgoal that policy is on. It reads where the episode stands
from the world (:class:`~.takeover.Progress`): an earlier subgoal whose effect is missing is
redone first, a stray object in hand is put down first, and it then plans from wherever the
agent stands (the expert's own shortest action sequences, :meth:`~.expert.Expert.plan_to`).
Asking changes nothing in the episode; the plan it returns is not executed unless the caller
executes it.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

from step_framework.types import SUBGOAL_INTERACTIONS, Action, BaseAction, Interaction

from .expert import Expert
from .takeover import Progress
from .tasks import objectnav_reached
from .world import MOVE_STEP

#: Re-plans (after giving up a pose whose render does not show the target) before giving up.
MAX_POSE_RETRIES = 3


@dataclass(frozen=True)
class Advice:
    """What the expert would do now.

    Attributes:
        kind: ``stop`` (the asked subgoal is done or arrived at), ``interaction``, ``move`` (the
            first action of a plan) or ``none`` (no pose reaches the target).
        works_on: the subgoal worked on; below the asked index when an earlier one is redone.
        reason: ``done``, ``arrived``, ``interact``, ``approach``, ``redo`` (an earlier subgoal
            first), ``put_down`` (a stray object first) or ``no_path``.
        action: the interaction, or the plan's first move.
        plan: the moves to the pose the expert heads for (``move`` only).
        poses: (x, y, heading) now and after each move of ``plan``.
        target: the instance acted on or headed for.
    """

    kind: str
    works_on: int
    reason: str
    action: Action | None = None
    plan: tuple[Action, ...] = ()
    poses: tuple[tuple[float, float, float], ...] = ()
    target: int | None = None


class Advisor:
    """Advice for one episode; ``expert`` lends its planning, ``progress`` reads the state."""

    def __init__(self, expert: Expert, progress: Progress) -> None:
        self.expert = expert
        self.progress = progress
        self.world = expert.world

    def advise(self, index: int, prefer: Collection[int] = ()) -> Advice:
        """The expert's next step for subgoal ``index``. ``prefer``: instances the policy could
        know about (seen, on its map); when the subgoal's own instance is not among them and an
        equivalent one is, the expert heads for that one, so the advice does not reveal where
        an unseen instance is."""
        p, w, x = self.progress, self.world, self.expert
        if index >= len(p.subgoals):
            return Advice("stop", index, "done")
        j = p.work_on(index)
        why = "redo" if j < index else "approach"
        stray = p.stray(j)
        if stray is not None:
            places = p.drop_places(stray)
            for place in places:
                if x._interactable(place):
                    return Advice("interaction", j, "put_down", Action(Interaction.PUT.value, object_id=place),
                                  target=place)
            return self._move(j, places, "put_down")
        action, target, _ = p.subgoals[j]
        if action == "navigate" and x.task_type == "objectnav":
            if objectnav_reached(w, str(target)):
                return Advice("stop", j, "arrived")
            every = sorted(i.iid for i in w.layout.instances.values() if i.category == target)
            known = [i for i in every if i in prefer]
            return self._move(j, known or every, why, objectnav=True)
        candidates = self._candidates(j, prefer if j == index else ())
        if action == "navigate":
            if any(c == w.held or x._interactable(c) for c in candidates):
                return Advice("stop", j, "arrived")
            return self._move(j, candidates, why)
        if j == index and p.holds(j):
            return Advice("stop", j, "done")
        for c in candidates:
            if x._interactable(c):
                return Advice("interaction", j, "redo" if j < index else "interact",
                              Action(SUBGOAL_INTERACTIONS[action], object_id=c), target=c)
        return self._move(j, candidates, why)

    def _candidates(self, j: int, prefer: Collection[int]) -> list[int]:
        """Subgoal j's instance, or the equivalent ones the policy knows when it does not know that one."""
        p, w = self.progress, self.world
        own = p.instance(j)
        known = [c for c in sorted(prefer) if c != own and p.equivalent(j, c)]
        if p.subgoals[j][0] == "put" and w.held is not None:
            known = [c for c in known if w.free_slots(c, w.held)]
        if not prefer or own in prefer or not known:
            return [own, *known] if own in prefer else [own]
        return known

    def _move(self, j: int, targets: list[int], reason: str, objectnav: bool = False) -> Advice:
        """The plan to the cheapest pose that sees and reaches one of ``targets``."""
        x = self.expert
        for _ in range(MAX_POSE_RETRIES):
            if not targets or not x.plan_to(targets, objectnav=objectnav):
                break
            plan, x.queue = tuple(x.queue), []
            assert x.pose_goal is not None
            if plan:
                return Advice("move", j, reason, plan[0], plan, self._poses(plan), target=x.pose_goal[4])
            x._blacklist_current(x.pose_goal[4])  # standing there, yet the target is not in reach and view
        return Advice("none", j, "no_path")

    def _poses(self, plan: tuple[Action, ...]) -> tuple[tuple[float, float, float], ...]:
        a = self.world.agent
        x, y, heading = a.x, a.y, a.heading
        out = [(x, y, heading)]
        for action in plan:
            if action.name == BaseAction.MOVE_AHEAD.value:
                h = math.radians(heading)
                x, y = round(x + MOVE_STEP * math.cos(h), 6), round(y + MOVE_STEP * math.sin(h), 6)
            elif action.name == BaseAction.ROTATE_LEFT.value:
                heading = (heading + self.world.rotate_step) % 360.0
            elif action.name == BaseAction.ROTATE_RIGHT.value:
                heading = (heading - self.world.rotate_step) % 360.0
            out.append((x, y, heading))
        return tuple(out)
