"""The simulator's state and rules: agent motion, object placement, interactions, state changes.

Pure Python (no SAPIEN): the renderer reads poses from here, and this module reads visibility
(pixel counts of the last segmentation) from the renderer through :attr:`World.visible_pixels`.
Rules follow ALFRED: an interaction needs its target visible and within ``reach_m`` of the
camera; one object is held at a time; Put needs an open receptacle with room; Slice needs a
held knife; a running faucet cleans what is in its sink, a running closed microwave heats what
is in it, a closed fridge cools what is in it (a burner heats what is in a pan or pot on it).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from step_framework.types import FailureCode

from .layout import GRID, Instance, Layout, point_free
from .params import PITCH_RANGE
from .vocabulary import (
    INFO,
    MOVABLE_RECEPTACLES,
    OPENABLE,
    SLICERS,
    TOGGLEABLE,
)

MOVE_STEP = GRID
#: Where the held object is carried, in the agent's body frame (forward, left, height).
HOLD_OFFSET = (0.32, -0.2, 0.95)


def reach_distance(lo: np.ndarray, hi: np.ndarray, eyes: np.ndarray) -> np.ndarray:
    """Distance (m) from each camera position in ``eyes`` (..., 3) to the nearest point of the box
    ``lo``..``hi`` (0 inside it): AI2-THOR's interaction distance, camera to object."""
    eyes = np.asarray(eyes, dtype=float)
    gap = np.maximum(np.maximum(lo - eyes, 0.0), eyes - hi)
    return np.sqrt((gap * gap).sum(axis=-1))


@dataclass
class AgentState:
    x: float
    y: float
    heading: float  # degrees, 0 = +x, CCW
    pitch: float  # degrees, positive looks down


@dataclass
class ObjectState:
    """Where a movable object is: in a slot of ``parent`` (or held when parent is None)."""

    parent: int | None
    slot: int | None
    rel_yaw: float


@dataclass(frozen=True)
class ActionResult:
    """What an action did: ``failure`` says why it failed (None on success), ``message`` in words."""

    success: bool
    message: str = ""
    failure: FailureCode | None = None


#: Every failure the rules report, by key: its code and the words for people. Stages read only
#: the code; a test rewords every template and checks that results stay the same.
MESSAGES: dict[str, tuple[FailureCode, str]] = {
    "blocked": (FailureCode.BLOCKED, "blocked: something is in the way"),
    "pitch_limit": (FailureCode.PITCH_LIMIT, "cannot look further (pitch limits {lo:.0f}..{hi:.0f} degrees)"),
    "unknown_action": (FailureCode.UNKNOWN_ACTION, "unknown action {action!r}"),
    "no_target": (FailureCode.NO_TARGET, "{action}: no valid target"),
    "structure": (FailureCode.NOT_INTERACTABLE, "{action}: a {name} cannot be interacted with"),
    "not_visible": (FailureCode.NOT_VISIBLE, "{action}: the {name} is not visible"),
    "out_of_reach": (FailureCode.OUT_OF_REACH, "{action}: the {name} is out of reach ({distance:.2f} m > {reach} m)"),
    "not_pickupable": (FailureCode.NOT_INTERACTABLE, "PickupObject: a {name} cannot be picked up"),
    "hands_full": (FailureCode.HANDS_FULL, "PickupObject: hands are full (holding a {held})"),
    "pickup_enclosed": (FailureCode.INSIDE_CLOSED, "PickupObject: the {name} is inside something closed"),
    "nothing_held": (FailureCode.NOT_HELD, "PutObject: not holding anything"),
    "not_receptacle": (FailureCode.NOT_INTERACTABLE, "PutObject: cannot put anything in/on a {name}"),
    "not_standing": (FailureCode.NOT_STANDING, "PutObject: the {name} must stand somewhere first"),
    "closed": (FailureCode.CLOSED, "PutObject: the {name} is closed"),
    "put_enclosed": (FailureCode.INSIDE_CLOSED, "PutObject: the {name} is inside something closed"),
    "no_room": (FailureCode.NO_ROOM, "PutObject: no room for the {held} in/on the {name}"),
    "not_openable": (FailureCode.NOT_INTERACTABLE, "{action}: a {name} cannot be opened or closed"),
    "already_open": (FailureCode.ALREADY, "{action}: the {name} is already {state}"),
    "not_toggleable": (FailureCode.NOT_INTERACTABLE, "{action}: a {name} cannot be switched"),
    "already_on": (FailureCode.ALREADY, "{action}: the {name} is already {state}"),
    "close_first": (FailureCode.OPEN, "{action}: close the {name} first"),
    "not_sliceable": (FailureCode.NOT_INTERACTABLE, "SliceObject: a {name} cannot be sliced"),
    "no_slicer": (FailureCode.NOT_HELD, "SliceObject: needs a knife in hand"),
    "slice_held": (FailureCode.TARGET_HELD, "SliceObject: put the {name} down first"),
    "already_sliced": (FailureCode.ALREADY, "SliceObject: the {name} is already sliced"),
}


def fail(key: str, **words: object) -> ActionResult:
    """The failed result ``key`` of :data:`MESSAGES`, its words filled in."""
    code, template = MESSAGES[key]
    return ActionResult(False, template.format(**words), code)


@dataclass
class World:
    """Mutable state of one episode's scene."""

    layout: Layout
    agent: AgentState
    eye_height: float = 1.5
    rotate_step: float = 90.0
    reach_m: float = 1.5
    objects: dict[int, ObjectState] = field(default_factory=dict)
    held: int | None = None
    is_open: dict[int, bool] = field(default_factory=dict)
    is_on: dict[int, bool] = field(default_factory=dict)
    sliced: set[int] = field(default_factory=set)
    clean: set[int] = field(default_factory=set)
    hot: set[int] = field(default_factory=set)
    cold: set[int] = field(default_factory=set)
    #: pixel count of each instance in the last rendered frame (set by the renderer)
    visible_pixels: dict[int, int] = field(default_factory=dict)
    min_visible_pixels: int = 4
    #: called before visibility is read, so a lazily rendering owner can bring the view up to date
    refresh: Callable[[], None] = field(default=lambda: None, repr=False)
    _lattice: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def from_layout(cls, layout: Layout, agent: AgentState, **kw) -> World:
        world = cls(layout, agent, **kw)
        for inst in layout.instances.values():
            if inst.slot is not None and INFO[inst.category].pickupable:
                host = layout.instances[inst.parent]  # type: ignore[index]
                world.objects[inst.iid] = ObjectState(inst.parent, inst.slot, inst.yaw - host.yaw)
            if inst.category in OPENABLE:
                world.is_open[inst.iid] = False
            if inst.category in TOGGLEABLE:
                world.is_on[inst.iid] = False
        return world

    # -- geometry -----------------------------------------------------------------------

    def inst(self, iid: int) -> Instance:
        return self.layout.instances[iid]

    def joint_q(self, iid: int) -> float:
        joint = self.inst(iid).model.joint
        if joint is None:
            return 0.0
        return joint.open_q if self.is_open.get(iid) else 0.0

    def pose(self, iid: int) -> tuple[float, float, float, float]:
        """World (x, y, z, yaw_deg) of an instance's local frame, following parents and the hand."""
        state = self.objects.get(iid)
        if state is None:
            inst = self.inst(iid)
            return inst.x, inst.y, inst.z, inst.yaw
        if state.parent is None:  # held
            a = self.agent
            h = math.radians(a.heading)
            f, l, z = HOLD_OFFSET
            return (a.x + f * math.cos(h) - l * math.sin(h), a.y + f * math.sin(h) + l * math.cos(h), z,
                    a.heading + state.rel_yaw)
        px, py, pz, pyaw = self.pose(state.parent)
        host = self.inst(state.parent)
        slot = host.model.slots[state.slot]  # type: ignore[index]
        sx, sy, sz = slot.pos
        if slot.link != "body" and host.model.joint is not None and host.model.joint.kind == "prismatic":
            sy -= self.joint_q(state.parent)
        a = math.radians(pyaw)
        return (px + math.cos(a) * sx - math.sin(a) * sy, py + math.sin(a) * sx + math.cos(a) * sy, pz + sz,
                pyaw + state.rel_yaw)

    def aabb(self, iid: int) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounding box (lo, hi) of an instance's model."""
        x, y, z, yaw = self.pose(iid)
        w, d, h = self.inst(iid).model.extent
        a = math.radians(yaw)
        c, s = abs(math.cos(a)), abs(math.sin(a))
        hx, hy = (c * w + s * d) / 2, (s * w + c * d) / 2
        return np.array([x - hx, y - hy, z]), np.array([x + hx, y + hy, z + h])

    def camera_position(self) -> np.ndarray:
        return np.array([self.agent.x, self.agent.y, self.eye_height])

    def distance_to(self, iid: int) -> float:
        """Reach distance (m): from the camera (:meth:`camera_position`) to the nearest point of
        the instance's box; interactions need it ≤ ``reach_m`` (AI2-THOR: 1.5 m)."""
        lo, hi = self.aabb(iid)
        return float(reach_distance(lo, hi, self.camera_position()))

    def floor_distance_to(self, iid: int) -> float:
        """Horizontal agent-to-closest-point distance (m), for ObjectNav."""
        lo, hi = self.aabb(iid)
        p = np.array([self.agent.x, self.agent.y])
        return float(np.linalg.norm(np.clip(p, lo[:2], hi[:2]) - p))

    def is_visible(self, iid: int) -> bool:
        self.refresh()
        return self.visible_pixels.get(iid, 0) >= self.min_visible_pixels

    def contents(self, iid: int) -> list[int]:
        """Objects directly in ``iid``'s slots."""
        return [o for o, s in self.objects.items() if s.parent == iid]

    def contents_deep(self, iid: int) -> list[int]:
        out = []
        for o in self.contents(iid):
            out.append(o)
            out += self.contents_deep(o)
        return out

    def receptacle_of(self, iid: int) -> int | None:
        state = self.objects.get(iid)
        return state.parent if state else None

    def enclosed(self, iid: int) -> bool:
        """Whether the object is inside a closed openable (directly or through a container)."""
        parent = self.receptacle_of(iid)
        while parent is not None:
            if parent in self.is_open and not self.is_open[parent]:
                return True
            parent = self.receptacle_of(parent)
        return False

    # -- navigation ---------------------------------------------------------------------

    def free_lattice(self) -> np.ndarray:
        """The layout's free lattice (:meth:`Layout.free_lattice`), found once: the furniture
        does not move during an episode. Read-only."""
        if self._lattice is None:
            self._lattice = self.layout.free_lattice()
            self._lattice.flags.writeable = False
        return self._lattice

    def _free_at(self, x: float, y: float) -> bool:
        r, c = y / GRID, x / GRID
        if abs(r - round(r)) < 1e-6 and abs(c - round(c)) < 1e-6:  # a lattice point: look it up
            self.free_lattice()
            r, c = int(round(r)), int(round(c))
            return 0 <= r < self._lattice.shape[0] and 0 <= c < self._lattice.shape[1] and bool(self._lattice[r, c])
        return point_free(self.layout, x, y)

    def move_ahead(self) -> ActionResult:
        h = math.radians(self.agent.heading)
        nx = round(self.agent.x + MOVE_STEP * math.cos(h), 6)
        ny = round(self.agent.y + MOVE_STEP * math.sin(h), 6)
        if not self._free_at(nx, ny):
            return fail("blocked")
        self.agent.x, self.agent.y = nx, ny
        return ActionResult(True)

    def rotate(self, sign: float) -> ActionResult:
        self.agent.heading = (self.agent.heading + sign * self.rotate_step) % 360.0
        return ActionResult(True)

    def look(self, delta: float) -> ActionResult:
        pitch = self.agent.pitch + delta
        if not PITCH_RANGE[0] - 1e-6 <= pitch <= PITCH_RANGE[1] + 1e-6:
            return fail("pitch_limit", lo=PITCH_RANGE[0], hi=PITCH_RANGE[1])
        self.agent.pitch = pitch
        return ActionResult(True)

    # -- interactions -------------------------------------------------------------------

    def check_target(self, iid: int | None, action: str) -> ActionResult | None:
        """A failure if ``iid`` cannot be interacted with now, else None."""
        if iid is None or iid not in self.layout.instances:
            return fail("no_target", action=action)
        inst = self.inst(iid)
        if INFO[inst.category].kind == "structure":
            return fail("structure", action=action, name=inst.category)
        if iid == self.held:
            return None
        if not self.is_visible(iid):
            return fail("not_visible", action=action, name=inst.category)
        if self.distance_to(iid) > self.reach_m:
            return fail("out_of_reach", action=action, name=inst.category, distance=self.distance_to(iid), reach=self.reach_m)
        return None

    def pickup(self, iid: int) -> ActionResult:
        name = self.inst(iid).category
        if not INFO[name].pickupable:
            return fail("not_pickupable", name=name)
        if self.held is not None:
            return fail("hands_full", held=self.inst(self.held).category)
        if self.enclosed(iid):
            return fail("pickup_enclosed", name=name)
        state = self.objects[iid]
        state.parent, state.slot = None, None
        state.rel_yaw = 0.0
        self.held = iid
        return ActionResult(True)

    def free_slots(self, receptacle: int, obj: int) -> list[int]:
        """The empty slots of ``receptacle`` that ``obj`` fits in."""
        taken = {s.slot for s in self.objects.values() if s.parent == receptacle}
        extent = self.inst(obj).model.extent
        return [k for k, s in enumerate(self.inst(receptacle).model.slots) if k not in taken and s.fits(extent)]

    def free_slot(self, receptacle: int, obj: int) -> int | None:
        """The free slot nearest the agent that ``obj`` fits in (None if there is none)."""
        host = self.inst(receptacle)
        options = self.free_slots(receptacle, obj)
        if not options:
            return None
        rx, ry, _, ryaw = self.pose(receptacle)
        a = math.radians(ryaw)

        def dist(k: int) -> float:
            sx, sy, _ = host.model.slots[k].pos
            wx, wy = rx + math.cos(a) * sx - math.sin(a) * sy, ry + math.sin(a) * sx + math.cos(a) * sy
            return math.hypot(wx - self.agent.x, wy - self.agent.y)

        return min(options, key=lambda k: (round(dist(k), 3), k))

    def put(self, receptacle: int) -> ActionResult:
        name = self.inst(receptacle).category
        if self.held is None:
            return fail("nothing_held")
        if receptacle == self.held or not INFO[name].receptacle:
            return fail("not_receptacle", name=name)
        if name in MOVABLE_RECEPTACLES and self.receptacle_of(receptacle) is None:
            return fail("not_standing", name=name)
        if receptacle in self.is_open and not self.is_open[receptacle]:
            return fail("closed", name=name)
        if self.enclosed(receptacle):
            return fail("put_enclosed", name=name)
        slot = self.free_slot(receptacle, self.held)
        if slot is None:
            return fail("no_room", held=self.inst(self.held).category, name=name)
        state = self.objects[self.held]
        state.parent, state.slot = receptacle, slot
        state.rel_yaw = round((self.agent.heading - self.pose(receptacle)[3]) % 360.0, 3)
        self.held = None
        return ActionResult(True)

    def open_close(self, iid: int, opening: bool) -> ActionResult:
        name = self.inst(iid).category
        verb = "OpenObject" if opening else "CloseObject"
        if name not in OPENABLE:
            return fail("not_openable", action=verb, name=name)
        if self.is_open[iid] == opening:
            return fail("already_open", action=verb, name=name, state="open" if opening else "closed")
        self.is_open[iid] = opening
        if opening and self.is_on.get(iid):
            self.is_on[iid] = False  # opening a running microwave stops it
        return ActionResult(True)

    def toggle(self, iid: int, on: bool) -> ActionResult:
        name = self.inst(iid).category
        verb = "ToggleObjectOn" if on else "ToggleObjectOff"
        if name not in TOGGLEABLE:
            return fail("not_toggleable", action=verb, name=name)
        if self.is_on[iid] == on:
            return fail("already_on", action=verb, name=name, state="on" if on else "off")
        if on and self.is_open.get(iid):
            return fail("close_first", action=verb, name=name)
        self.is_on[iid] = on
        return ActionResult(True)

    def slice(self, iid: int) -> ActionResult:
        name = self.inst(iid).category
        if not INFO[name].sliceable:
            return fail("not_sliceable", name=name)
        if self.held is None or self.inst(self.held).category not in SLICERS:
            return fail("no_slicer")
        if iid == self.held:
            return fail("slice_held", name=name)
        if iid in self.sliced:
            return fail("already_sliced", name=name)
        self.sliced.add(iid)
        return ActionResult(True)

    # -- state rules --------------------------------------------------------------------

    def apply_rules(self) -> None:
        """ALFRED's state changes, applied after every action."""
        for iid, on in self.is_on.items():
            inst = self.inst(iid)
            if not on:
                continue
            if inst.category == "Faucet" and inst.faucet_of is not None:
                self.clean.update(self.contents_deep(inst.faucet_of))
            elif inst.category == "Microwave" and not self.is_open[iid]:
                self.hot.update(self.contents_deep(iid))
            elif inst.category == "Toaster":
                self.hot.update(self.contents_deep(iid))
            elif inst.category == "StoveBurner":
                for pan in self.contents(iid):
                    self.hot.update(self.contents_deep(pan))
        for iid, is_open in self.is_open.items():
            if self.inst(iid).category == "Fridge" and not is_open:
                self.cold.update(self.contents_deep(iid))

