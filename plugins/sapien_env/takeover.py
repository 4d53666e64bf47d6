"""Where an episode stands, from the world's state alone: what the expert must do next.

:class:`Progress` reads a task's subgoals against the current :class:`~.world.World`, not
against what was done so far, so the expert can take over whatever another policy (the learner
of an on-policy round) left: a subgoal half done, an object held, or one put in the wrong place.

For the asked subgoal i it finds the first subgoal j ≤ i whose effect should hold by now and
does not (:meth:`Progress.work_on`): a pickup whose object is not in hand (no later put of it
before i), a put whose object is not in the receptacle (no later pickup of it), an open or close
not in force (no later opposite), a toggle not in force, a slice not made; a toggle-on undone by
its toggle-off (a close of a Fridge undone by its open) leaves the state it caused (clean, hot,
cold) as its effect. Navigation leaves no effect. j < i means an earlier subgoal must be redone
first, and what it needs in turn (read as of j) before it; j == i the asked one is next.

Effects count by category, as the goal conditions do. When the state holds through another
instance of the same category (the learner picked up the second Apple), that instance takes
over the role (:meth:`Progress.bound`) for the rest of the episode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .vocabulary import MOVABLE_RECEPTACLES, OBJECT_RECEPTACLES, OPENABLE
from .world import World

#: The state a station's toggle-on (or a Fridge's close) gives what is inside.
_STATE_OF_STATION = {"Faucet": "clean", "Microwave": "hot", "Toaster": "hot", "StoveBurner": "hot", "Fridge": "cold"}
#: The action that undoes each one.
_UNDO = {"pickup": "put", "put": "pickup", "open": "close", "close": "open", "toggle_on": "toggle_off",
         "toggle_off": "toggle_on"}


@dataclass
class Progress:
    """A task's subgoals ``(action, target, receptacle)`` with their instances ``ids`` (a put's
    is its receptacle), read against ``world``."""

    world: World
    subgoals: list[tuple[str, str | None, str | None]]
    ids: list[int]
    binding: dict[int, int] = field(default_factory=dict)

    # -- instances -----------------------------------------------------------------------

    def bound(self, iid: int) -> int:
        """The instance that plays ``iid``'s role now."""
        return self.binding.get(iid, iid)

    def instance(self, j: int) -> int:
        return self.bound(self.ids[j])

    def _rebind(self, j: int, iid: int) -> None:
        """Let ``iid`` play subgoal j's role; the role ``iid`` played (if any) goes to j's old
        instance, so two instances of a category swap (the second Apple picked up first)."""
        own = self.instance(j)
        if iid == own:
            return
        for original, now in list(self.binding.items()):
            if now == iid:
                self.binding[original] = own
        if iid in self.ids and iid not in self.binding:
            self.binding[iid] = own
        self.binding[self.ids[j]] = iid

    def category(self, iid: int) -> str:
        return self.world.inst(iid).category

    def _of(self, category: str | None) -> list[int]:
        return sorted(o for o in self.world.objects if self.category(o) == category)

    # -- what should hold ----------------------------------------------------------------

    def _undone_between(self, j: int, i: int) -> bool:
        """Whether a subgoal in (j, i) undoes subgoal j (so j's own effect no longer counts)."""
        action, target, _ = self.subgoals[j]
        undo = _UNDO.get(action)
        if undo is None:
            return False
        for k in range(j + 1, i):
            a, t, _ = self.subgoals[k]
            if a != undo:
                continue
            if action in ("pickup", "put") and t == target:
                return True
            if action not in ("pickup", "put") and self.ids[k] == self.ids[j]:
                return True
        return False

    def _state_effect(self, j: int) -> str | None:
        """The state (clean, hot, cold) subgoal j gives what is inside its station, if any."""
        action, _, _ = self.subgoals[j]
        station = self.category(self.instance(j))
        if action == "toggle_on" or (action == "close" and station == "Fridge"):
            return _STATE_OF_STATION.get(station)
        return None

    def _last_put_target(self, j: int) -> str | None:
        return next((self.subgoals[k][1] for k in range(j - 1, -1, -1) if self.subgoals[k][0] == "put"), None)

    def holds(self, j: int, i: int | None = None) -> bool:
        """Whether subgoal j's effect holds now, as it should by subgoal ``i`` (default j + 1)."""
        i = j + 1 if i is None else i
        w = self.world
        action, target, receptacle = self.subgoals[j]
        if action == "navigate":
            return True
        if self._undone_between(j, i):
            state = self._state_effect(j)
            put = self._last_put_target(j)
            if state is None or put is None:
                return True
            changed = {"clean": w.clean, "hot": w.hot, "cold": w.cold}[state]
            return any(o in changed for o in self._of(put))
        iid = self.instance(j)
        if action == "pickup":
            if w.held is not None and self.category(w.held) == target:
                self._rebind(j, w.held)
                return True
            return False
        if action == "put":
            return self._put_holds(j, i)
        if action in ("open", "close"):
            return w.is_open.get(iid) == (action == "open")
        if action in ("toggle_on", "toggle_off"):
            return w.is_on.get(iid) == (action == "toggle_on")
        if action == "slice":
            done = [o for o in self._of(target) if o in w.sliced]
            if done:
                self._rebind(j, iid if iid in done else done[0])
            return bool(done)
        return False

    def _put_holds(self, j: int, i: int) -> bool:
        """A put holds when its object (the instance its pickup bound) lies in a receptacle of
        the put's category; that receptacle then plays the put's receptacle."""
        _, target, receptacle = self.subgoals[j]
        w = self.world
        pickup = next((k for k in range(j - 1, -1, -1) if self.subgoals[k][0] == "pickup"
                       and self.subgoals[k][1] == target), None)
        objects = [self.instance(pickup)] if pickup is not None else self._of(target)
        hosts = [r for o in objects if (r := w.receptacle_of(o)) is not None and self.category(r) == receptacle]
        if not hosts:
            return False
        if self.instance(j) not in hosts:
            self._rebind(j, hosts[0])
        return True

    def work_on(self, i: int) -> int:
        """The first subgoal ≤ i to work on now (see the module docstring): the first one whose
        effect is missing by i, or what that one needs first (a pickup from a fridge closed again
        since needs the open before it)."""
        for j in range(min(i, len(self.subgoals))):
            if not self.holds(j, i):
                return self.work_on(j)
        return i

    def in_hand(self, j: int) -> str | None:
        """The category that should be held when subgoal j is worked on (by the subgoal order)."""
        held: str | None = None
        for action, target, _ in self.subgoals[:j]:
            if action == "pickup":
                held = target
            elif action == "put" and target == held:
                held = None
        return held

    def stray(self, j: int) -> int | None:
        """The held object, if it should not be in hand for subgoal j (it must be put down first)."""
        held = self.world.held
        if held is None or self.category(held) == self.in_hand(j):
            return None
        return held

    def drop_places(self, obj: int, limit: int = 8) -> list[int]:
        """The receptacles (nearest first) where the stray ``obj`` can be put down now; none of
        a category the task puts things in (it would take their room)."""
        w = self.world
        needed = {r for a, _, r in self.subgoals if a == "put"}
        accepts = set(OBJECT_RECEPTACLES.get(self.category(obj), ())) - needed
        places = [i.iid for i in w.layout.instances.values()
                  if i.category in accepts and i.category not in MOVABLE_RECEPTACLES and i.iid not in w.objects
                  and not (i.category in OPENABLE and not w.is_open.get(i.iid, False)) and w.free_slots(i.iid, obj)]
        a = w.agent
        places.sort(key=lambda r: ((w.inst(r).x - a.x) ** 2 + (w.inst(r).y - a.y) ** 2, r))
        return places[:limit]

    def equivalent(self, j: int, iid: int) -> bool:
        """Whether ``iid`` can play subgoal j's instance: the same category, the same states
        (sliced, clean, hot, cold, open, on), not held and not already where a put wants it."""
        w, own = self.world, self.instance(j)
        if iid == own:
            return True
        if self.category(iid) != self.category(own) or iid == w.held:
            return False
        for states in (w.sliced, w.clean, w.hot, w.cold):
            if (iid in states) != (own in states):
                return False
        if w.is_open.get(iid) != w.is_open.get(own) or w.is_on.get(iid) != w.is_on.get(own):
            return False
        if iid in w.objects and w.receptacle_of(iid) is not None:
            placed_in = self.category(w.receptacle_of(iid))  # type: ignore[arg-type]
            if any(a == "put" and t == self.category(iid) and r == placed_in for a, t, r in self.subgoals):
                return False
        return True
