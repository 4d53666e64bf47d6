"""Seeded procedural apartments: rooms, doorways, walls, floors, furniture and objects.

Pure Python and numpy (no SAPIEN); the same seed always gives the same :class:`Layout`.
Rooms are axis-aligned rectangles on a 0.5 m raster cut guillotine-style from the apartment's
footprint; every cut gets a 1 m doorway, so the rooms are connected. Furniture stands against
the walls (or in the middle: tables) with its front facing the room, axis-aligned; a piece is
kept only if every free cell of the 0.25 m navigation lattice stays connected and the piece
can be reached. Objects sit on the slots of plausible receptacles for their category.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import cv2
import numpy as np

from . import shapes
from .shapes import Model, Part, Slot, box, jitter
from .vocabulary import MOVABLE_RECEPTACLES, OBJECT_RECEPTACLES

GRID = 0.25  # navigation lattice step (m)
AGENT_RADIUS = 0.18
WALL_HALF = 0.05  # each room's half of a wall
WALL_HEIGHT = 2.5
DOOR_WIDTH = 1.0
COUNTER_H = 0.9
UNIT_W = 0.6
CENTRE_GAP = 0.8  # free-standing tables keep this much floor to any other piece

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1


@dataclass
class Room:
    """One room: its type, rectangle, wall and floor look."""

    index: int
    kind: str
    rect: Rect
    wall_color: tuple[float, float, float]
    floor_color: tuple[float, float, float]
    carpeted: bool
    floor_tiles: bool


@dataclass
class Instance:
    """One thing in the scene: structure, furniture, fixture or object.

    ``x, y, z, yaw`` place the model's local frame in the world (yaw in degrees; furniture is
    always a multiple of 90). ``parent`` / ``slot`` say where an object (or an appliance on a
    counter) sits. ``footprint`` is the world rectangle that blocks the agent (None if it does
    not block). ``faucet_of`` links a faucet to its sink.
    """

    iid: int
    category: str
    room: int
    x: float
    y: float
    z: float
    yaw: float
    model: Model
    parent: int | None = None
    slot: int | None = None
    footprint: Rect | None = None
    faucet_of: int | None = None


@dataclass
class Layout:
    """A generated apartment."""

    seed: int
    rooms: list[Room]
    doors: list[Rect]
    walls: list[tuple[Rect, int]]  # (rect, room index)
    instances: dict[int, Instance]
    bounds: Rect
    rugs: list[int] = field(default_factory=list)
    style: dict[str, object] = field(default_factory=dict)

    # -- queries ------------------------------------------------------------------------

    def by_category(self, category: str) -> list[Instance]:
        return [i for i in self.instances.values() if i.category == category]

    def obstacles(self) -> list[Rect]:
        """Rectangles that block the agent: walls and furniture footprints."""
        rects = [r for r, _ in self.walls]
        rects += [i.footprint for i in self.instances.values() if i.footprint is not None]
        return rects

    def lattice_shape(self) -> tuple[int, int]:
        """(rows, cols) of the navigation lattice; point (r, c) is world (c·GRID, r·GRID)."""
        x0, y0, x1, y1 = self.bounds
        return int(round(y1 / GRID)) + 1, int(round(x1 / GRID)) + 1

    def free_lattice(self) -> np.ndarray:
        """Bool (rows, cols): lattice points where the agent fits."""
        rows, cols = self.lattice_shape()
        return free_points(self, np.arange(cols) * GRID, np.arange(rows) * GRID)


def rect_distance(xs: np.ndarray, ys: np.ndarray, rect: Rect) -> np.ndarray:
    """Distance from each (x, y) of the broadcast grids to a rectangle (0 inside)."""
    x0, y0, x1, y1 = rect
    dx = np.maximum(np.maximum(x0 - xs, 0.0), xs - x1)
    dy = np.maximum(np.maximum(y0 - ys, 0.0), ys - y1)
    return np.hypot(dx, dy)


def free_points(layout: Layout, xs: np.ndarray, ys: np.ndarray, radius: float = AGENT_RADIUS) -> np.ndarray:
    """Bool grid (len(ys), len(xs)): whether an agent disk at (x, y) touches no obstacle and
    lies inside a room."""
    gx, gy = np.meshgrid(xs, ys)
    inside = np.zeros(gx.shape, dtype=bool)
    for room in layout.rooms:
        x0, y0, x1, y1 = room.rect
        inside |= (gx > x0) & (gx < x1) & (gy > y0) & (gy < y1)
    for door in layout.doors:
        x0, y0, x1, y1 = door
        inside |= (gx >= x0) & (gx <= x1) & (gy >= y0) & (gy <= y1)
    free = inside
    for rect in layout.obstacles():
        free &= rect_distance(gx, gy, rect) >= radius
    return free


def point_free(layout: Layout, x: float, y: float) -> bool:
    return bool(free_points(layout, np.array([x]), np.array([y]))[0, 0])


def components(free: np.ndarray) -> np.ndarray:
    """4-connected component labels of ``free``: 0 where blocked, 1..n on the n components."""
    _, labels = cv2.connectedComponents(free.astype(np.uint8), connectivity=4, ltype=cv2.CV_32S)
    return labels


# --------------------------------------------------------------------------- geometry helpers


def local_to_world(inst: Instance, p: tuple[float, float, float]) -> tuple[float, float, float]:
    a = math.radians(inst.yaw)
    c, s = math.cos(a), math.sin(a)
    return (inst.x + c * p[0] - s * p[1], inst.y + s * p[0] + c * p[1], inst.z + p[2])


def footprint_rect(x: float, y: float, yaw: float, w: float, d: float) -> Rect:
    if int(round(yaw)) % 180 == 0:
        return (x - w / 2, y - d / 2, x + w / 2, y + d / 2)
    return (x - d / 2, y - w / 2, x + d / 2, y + w / 2)


def overlaps(a: Rect, b: Rect, gap: float = 0.0) -> bool:
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def _q(value: float, step: float = 0.5) -> float:
    return round(round(value / step) * step, 4)


# --------------------------------------------------------------------------- rooms


ROOM_COLORS = {
    "Kitchen": ((0.93, 0.9, 0.82), (0.82, 0.86, 0.9), (0.95, 0.95, 0.95)),
    "LivingRoom": ((0.86, 0.78, 0.66), (0.78, 0.83, 0.74), (0.92, 0.88, 0.8)),
    "Bedroom": ((0.75, 0.8, 0.88), (0.88, 0.8, 0.82), (0.9, 0.9, 0.86)),
    "Bathroom": ((0.85, 0.92, 0.95), (0.95, 0.95, 0.95), (0.8, 0.9, 0.85)),
}
FLOOR_COLORS = {
    "Kitchen": ((0.75, 0.72, 0.68), (0.55, 0.55, 0.58), (0.85, 0.82, 0.75)),
    "LivingRoom": ((0.55, 0.38, 0.24), (0.65, 0.5, 0.33), (0.45, 0.32, 0.22)),
    "Bedroom": ((0.6, 0.45, 0.3), (0.5, 0.36, 0.25), (0.7, 0.58, 0.42)),
    "Bathroom": ((0.88, 0.88, 0.9), (0.7, 0.78, 0.82), (0.8, 0.8, 0.78)),
}
CARPET_COLORS = ((0.55, 0.2, 0.2), (0.25, 0.35, 0.55), (0.6, 0.55, 0.45), (0.35, 0.45, 0.3), (0.45, 0.4, 0.5))


def _room_types(n: int, rng: random.Random) -> list[str]:
    if n == 1:
        return [rng.choice(["Kitchen", "LivingRoom", "Bedroom", "Bathroom"])]
    if n == 2:
        return ["Kitchen", rng.choice(["LivingRoom", "Bedroom"])]
    if n == 3:
        return ["Kitchen", "LivingRoom", rng.choice(["Bedroom", "Bathroom"])]
    return ["Kitchen", "LivingRoom", "Bedroom", "Bathroom"]


def _cut_rooms(n: int, rng: random.Random, scale: float) -> tuple[list[Rect], list[tuple[int, int, str]]]:
    """Room rectangles and the cuts between them as (room a, room b, 'x'|'y')."""
    span = lambda lo, hi: _q(rng.uniform(lo, hi) * scale)  # noqa: E731
    if n == 1:
        w, d = span(3.5, 5.5), span(3.5, 5.5)
        return [(0, 0, w, d)], []
    if n == 2:
        w1, w2, d = span(3.0, 5.0), span(3.0, 5.0), span(3.5, 5.0)
        return [(0, 0, w1, d), (w1, 0, w1 + w2, d)], [(0, 1, "x")]
    if n == 3:
        w1, w2, d = span(3.5, 5.0), span(3.0, 4.5), span(5.5, 7.5)
        d1 = _q(rng.uniform(2.5, d - 3.0))
        return [(0, 0, w1, d), (w1, 0, w1 + w2, d1), (w1, d1, w1 + w2, d)], [(0, 1, "x"), (1, 2, "y")]
    w1, w2, d = span(3.5, 5.0), span(3.0, 4.5), span(6.0, 8.0)
    d1 = _q(rng.uniform(3.0, d - 3.0))
    d2 = _q(rng.uniform(2.5, d - 3.0))
    rects = [(0, 0, w1, d1), (0, d1, w1, d), (w1, 0, w1 + w2, d2), (w1, d2, w1 + w2, d)]
    a = rng.choice([0, 1])
    b = 2 if overlap_len(rects[a], rects[2], "x") >= overlap_len(rects[a], rects[3], "x") else 3
    return rects, [(0, 1, "y"), (2, 3, "y"), (a, b, "x")]


def overlap_len(a: Rect, b: Rect, axis: str) -> float:
    """Length of the shared wall of two rooms split along ``axis``."""
    if axis == "x":
        return min(a[3], b[3]) - max(a[1], b[1])
    return min(a[2], b[2]) - max(a[0], b[0])


def _doorway(a: Rect, b: Rect, axis: str, rng: random.Random) -> Rect | None:
    if axis == "x":
        lo, hi = max(a[1], b[1]) + 0.5, min(a[3], b[3]) - 0.5 - DOOR_WIDTH
        if hi < lo:
            return None
        s = round(rng.randint(0, int(round((hi - lo) / GRID))) * GRID + lo, 4)
        x = a[2] if abs(a[2] - b[0]) < 1e-6 else a[0]
        return (x - WALL_HALF, s, x + WALL_HALF, s + DOOR_WIDTH)
    lo, hi = max(a[0], b[0]) + 0.5, min(a[2], b[2]) - 0.5 - DOOR_WIDTH
    if hi < lo:
        return None
    s = round(rng.randint(0, int(round((hi - lo) / GRID))) * GRID + lo, 4)
    y = a[3] if abs(a[3] - b[1]) < 1e-6 else a[1]
    return (s, y - WALL_HALF, s + DOOR_WIDTH, y + WALL_HALF)


def _walls(room: Room, doors: list[Rect]) -> list[Rect]:
    """The room's half-walls (inside its rectangle), with doorway gaps."""
    x0, y0, x1, y1 = room.rect
    t = WALL_HALF
    sides = [("y", y0, y0 + t, x0, x1), ("y", y1 - t, y1, x0, x1), ("x", x0, x0 + t, y0, y1), ("x", x1 - t, x1, y0, y1)]
    out: list[Rect] = []
    for axis, a, b, lo, hi in sides:
        cuts = []
        for d in doors:
            if axis == "y" and d[1] <= a + 1e-6 and d[3] >= b - 1e-6 and d[2] - d[0] > 0.5:
                cuts.append((d[0], d[2]))
            if axis == "x" and d[0] <= a + 1e-6 and d[2] >= b - 1e-6 and d[3] - d[1] > 0.5:
                cuts.append((d[1], d[3]))
        start = lo
        for c0, c1 in sorted(cuts):
            if c0 > start:
                out.append((start, a, c0, b) if axis == "y" else (a, start, b, c0))
            start = max(start, c1)
        if start < hi:
            out.append((start, a, hi, b) if axis == "y" else (a, start, b, hi))
    return out


# --------------------------------------------------------------------------- generator


class _Builder:
    def __init__(self, seed: int, n_rooms: int, object_seed: int) -> None:
        self.rng = random.Random(seed)
        self.object_seed = object_seed
        self.seed = seed
        self.n_rooms = n_rooms
        self.instances: dict[int, Instance] = {}
        self.next_id = 1
        self.keepout: list[Rect] = []
        self.centre: set[int] = set()

    def add(self, category: str, room: int, x: float, y: float, z: float, yaw: float, model: Model, **kw) -> Instance:
        inst = Instance(self.next_id, category, room, round(x, 4), round(y, 4), round(z, 4), yaw, model, **kw)
        self.instances[inst.iid] = inst
        self.next_id += 1
        return inst

    # -- layout ------------------------------------------------------------------------

    def build(self) -> Layout:
        rng = self.rng
        scale = rng.choice([0.9, 1.0, 1.1])
        rects, cuts = _cut_rooms(self.n_rooms, rng, scale)
        types = _room_types(self.n_rooms, rng)
        order = sorted(range(len(rects)), key=lambda i: (rects[i][2] - rects[i][0]) * (rects[i][3] - rects[i][1]))
        kinds = [""] * len(rects)
        if "Bathroom" in types and len(rects) > 1:
            kinds[order[0]] = "Bathroom"
            types.remove("Bathroom")
        rng.shuffle(types)
        for i in range(len(rects)):
            if not kinds[i]:
                kinds[i] = types.pop()
        rooms = []
        for i, (rect, kind) in enumerate(zip(rects, kinds)):
            carpeted = kind in ("LivingRoom", "Bedroom") and rng.random() < 0.35
            floor = rng.choice(CARPET_COLORS) if carpeted else rng.choice(FLOOR_COLORS[kind])
            rooms.append(Room(i, kind, rect, jitter(rng, rng.choice(ROOM_COLORS[kind]), 0.03), jitter(rng, floor, 0.04),
                              carpeted, kind == "Bathroom" or (kind == "Kitchen" and rng.random() < 0.6)))
        doors = []
        for a, b, axis in cuts:
            door = _doorway(rects[a], rects[b], axis, rng)
            if door is not None:
                doors.append(door)
        walls = [(w, room.index) for room in rooms for w in _walls(room, doors)]
        bounds = (0.0, 0.0, max(r[2] for r in rects), max(r[3] for r in rects))
        self.layout = Layout(self.seed, rooms, doors, walls, self.instances, bounds,
                             style={"scale": scale, "room_types": kinds, "object_seed": self.object_seed})
        for door in doors:
            cx, cy = (door[0] + door[2]) / 2, (door[1] + door[3]) / 2
            self.keepout.append((cx - 0.9, cy - 0.9, cx + 0.9, cy + 0.9))
        for room in rooms:
            self.add("Carpet" if room.carpeted else "Floor", room.index, 0, 0, 0, 0, Model([], (0, 0, 0)))
            self.add("Wall", room.index, 0, 0, 0, 0, Model([], (0, 0, 0)))
        for room in rooms:
            {"Kitchen": self.kitchen, "LivingRoom": self.living_room, "Bedroom": self.bedroom,
             "Bathroom": self.bathroom}[room.kind](room)
        self.rng = random.Random(self.object_seed * 7919 + 17)
        for room in rooms:
            self.populate(room)
        return self.layout

    # -- furniture placement -------------------------------------------------------------

    def _gap(self, where: str, other: Instance) -> float:
        """Clearance to keep from ``other``: a walkable lane around free-standing pieces."""
        return CENTRE_GAP if where == "centre" or other.iid in self.centre else 0.02

    def _connected_ok(self) -> bool:
        """All free lattice points form one component and every piece can be reached."""
        free = self.layout.free_lattice()
        labels = components(free)
        if labels.max() != 1:
            return False
        rows, cols = free.shape
        gx, gy = np.meshgrid(np.arange(cols) * GRID, np.arange(rows) * GRID)
        for inst in self.instances.values():
            if inst.footprint is not None and not (free & (rect_distance(gx, gy, inst.footprint) <= 0.45)).any():
                return False
        return True

    def place(self, room: Room, category: str, model: Model, where: str = "wall", z: float = 0.0,
              tries: int = 40) -> Instance | None:
        """Put a floor-standing piece in ``room``; None if nothing fits."""
        rng = self.rng
        w, d = model.extent[0], model.extent[1]
        x0, y0, x1, y1 = room.rect
        ix0, iy0, ix1, iy1 = x0 + WALL_HALF, y0 + WALL_HALF, x1 - WALL_HALF, y1 - WALL_HALF
        for _ in range(tries):
            if where == "wall":
                side = rng.choice("NSEW")
                yaw = {"N": 0.0, "S": 180.0, "E": -90.0, "W": 90.0}[side]
                if side in "NS":
                    lo, hi = ix0 + w / 2, ix1 - w / 2
                    if hi < lo:
                        continue
                    x = _q(rng.uniform(lo, hi), 0.05)
                    x = min(max(x, lo), hi)
                    y = iy1 - d / 2 if side == "N" else iy0 + d / 2
                else:
                    lo, hi = iy0 + w / 2, iy1 - w / 2
                    if hi < lo:
                        continue
                    y = min(max(_q(rng.uniform(lo, hi), 0.05), lo), hi)
                    x = ix1 - d / 2 if side == "E" else ix0 + d / 2
            else:  # centre: anywhere inside with a margin
                yaw = rng.choice([0.0, 90.0, 180.0, -90.0])
                fw, fd = (w, d) if yaw in (0.0, 180.0) else (d, w)
                lo_x, hi_x = ix0 + fw / 2 + 0.75, ix1 - fw / 2 - 0.75
                lo_y, hi_y = iy0 + fd / 2 + 0.75, iy1 - fd / 2 - 0.75
                if hi_x < lo_x or hi_y < lo_y:
                    return None
                x, y = _q(rng.uniform(lo_x, hi_x), 0.05), _q(rng.uniform(lo_y, hi_y), 0.05)
            rect = footprint_rect(x, y, yaw, w, d)
            if any(overlaps(rect, k) for k in self.keepout):
                continue
            if any(i.footprint and overlaps(rect, i.footprint, self._gap(where, i)) for i in self.instances.values()):
                continue
            inst = self.add(category, room.index, x, y, z, yaw, model, footprint=rect)
            if where == "centre":
                self.centre.add(inst.iid)
            if self._connected_ok():
                return inst
            del self.instances[inst.iid]
            self.next_id -= 1
        return None

    def on_top(self, host: Instance, category: str, model: Model, local: tuple[float, float, float]) -> Instance:
        """A fixture standing on a piece of furniture (not blocking, not in a slot)."""
        x, y, z = local_to_world(host, local)
        return self.add(category, host.room, x, y, z, host.yaw, model, parent=host.iid)

    def _clear_slots_under(self, host: Instance, local_x: float, half: float) -> None:
        """Remove the host's slots that an appliance standing at local_x covers."""
        host.model.slots = [s for s in host.model.slots if abs(s.pos[0] - local_x) > half + 0.05]

    # -- rooms ---------------------------------------------------------------------------

    def counter_run(self, room: Room, units: list[str], appliances: list[str], bathroom: bool = False) -> bool:
        """A counter run along a wall: cabinets/drawers/sink/stove units under one CounterTop."""
        rng = self.rng
        n = len(units)
        w, d = n * UNIT_W, UNIT_W
        body = jitter(rng, rng.choice([(0.92, 0.92, 0.9), (0.45, 0.3, 0.2), (0.35, 0.45, 0.55), (0.7, 0.7, 0.66)]), 0.03)
        top = jitter(rng, rng.choice([(0.2, 0.2, 0.22), (0.85, 0.84, 0.8), (0.55, 0.5, 0.45)]), 0.03)
        h = COUNTER_H - 0.04
        parts: list[Part] = []
        slots: list[Slot] = []
        xs = [(-w / 2 + UNIT_W * (k + 0.5)) for k in range(n)]
        for kind, ux in zip(units, xs):
            if kind == "sink":
                parts += [box(ux, -d / 2 + 0.06, h, UNIT_W, 0.12, 0.04, top), box(ux, d / 2 - 0.06, h, UNIT_W, 0.12, 0.04, top),
                          box(ux - 0.265, 0, h, 0.07, d, 0.04, top), box(ux + 0.265, 0, h, 0.07, d, 0.04, top)]
            elif kind == "stove":
                parts.append(box(ux, 0, h, UNIT_W, d, 0.04, (0.08, 0.08, 0.08), roughness=0.2))
            else:
                parts.append(box(ux, 0, h, UNIT_W, d, 0.04, top, roughness=0.3))
                slots += shapes.grid_slots(UNIT_W, d, COUNTER_H, cx=ux)
            if kind in ("plain", "sink", "stove"):
                # the sink's carcass stops under the basin, a front panel closes the gap
                carcass = COUNTER_H - 0.18 if kind == "sink" else h
                parts.append(box(ux, 0.01, 0, UNIT_W, d - 0.02, carcass, body))
                parts.append(box(ux, -d / 2 + 0.01, 0, UNIT_W, 0.02, h, body))
                parts.append(box(ux, -d / 2 - 0.001, 0.08, UNIT_W - 0.02, 0.01, h - 0.12, jitter(rng, body, 0.05)))
        model = Model(parts, (w, d, COUNTER_H), slots)
        counter = self.place(room, "CounterTop", model, "wall", tries=60)
        if counter is None:
            return False
        for kind, ux in zip(units, xs):
            if kind == "cabinet":
                self.on_top(counter, "Cabinet", shapes.base_cabinet(rng, body, h=h), (ux, 0, 0))
            elif kind == "drawer":
                self.on_top(counter, "Drawer", shapes.drawer_unit(rng, body, h=h), (ux, 0, 0))
            elif kind == "sink":
                sink = self.on_top(counter, "Sink", shapes.sink_basin(rng, kitchen=not bathroom), (ux, 0, COUNTER_H - 0.16))
                tap = self.on_top(counter, "Faucet", shapes.faucet(rng), (ux, d / 2 - 0.06, COUNTER_H))
                tap.faucet_of = sink.iid
            elif kind == "stove":
                for dx in (-0.14, 0.14):
                    self.on_top(counter, "StoveBurner", shapes.burner(rng), (ux + dx, rng.choice([-0.12, 0.1]), COUNTER_H))
        plain = [ux for kind, ux in zip(units, xs) if kind not in ("sink", "stove")]
        rng.shuffle(plain)
        for category, ux in zip(appliances, plain):
            model = shapes.FURNITURE_SHAPES[category](rng)
            self.on_top(counter, category, model, (ux, 0.05, COUNTER_H))
            self._clear_slots_under(counter, ux, model.extent[0] / 2)
        return True

    def kitchen(self, room: Room) -> None:
        rng = self.rng
        x0, y0, x1, y1 = room.rect
        longest = max(x1 - x0, y1 - y0) - 0.2
        n = max(4, min(int(longest / UNIT_W) - 1, rng.randint(5, 7)))
        units = ["sink", "stove", "cabinet", "drawer"] + [rng.choice(["cabinet", "drawer", "plain", "cabinet"]) for _ in range(n - 4)]
        rng.shuffle(units)
        appliances = ["Microwave"] + [a for a in ("Toaster", "CoffeeMachine") if rng.random() < 0.7]
        while True:
            fitting = appliances[: max(1, sum(u not in ("sink", "stove") for u in units) - 1)]
            if self.counter_run(room, units, fitting) or n <= 3:
                break
            n -= 1  # too long for this kitchen: drop a unit, never the sink or the stove
            rest = [u for u in units if u not in ("sink", "stove")][: n - 2]
            units = ["sink", "stove", *rest]
            rng.shuffle(units)
        self.place(room, "Fridge", shapes.fridge(rng), "wall")
        if rng.random() < 0.8:
            self.place(room, "DiningTable", shapes.dining_table(rng), "centre")
        self.place(room, "GarbageCan", shapes.garbage_can(rng), "wall")
        if rng.random() < 0.4:
            self.place(room, "Shelf", shapes.shelf(rng), "wall")

    def _lamp_on(self, host: Instance | None, local: tuple[float, float, float] = (0.0, 0.05, 0.0)) -> None:
        if host is not None:
            x, y, z = local
            self.on_top(host, "DeskLamp", shapes.desk_lamp(self.rng), (x, y, host.model.extent[2]))
            host.model.slots = [s for s in host.model.slots if math.hypot(s.pos[0] - x, s.pos[1] - y) > 0.2]

    def living_room(self, room: Room) -> None:
        rng = self.rng
        self.place(room, "Sofa", shapes.sofa(rng), "wall")
        stand = self.place(room, "TVStand", shapes.tv_stand(rng), "wall")
        if stand is not None:
            self.on_top(stand, "Television", shapes.television(rng), (0.0, 0.05, stand.model.extent[2]))
        self.place(room, "CoffeeTable", shapes.coffee_table(rng), "centre")
        if rng.random() < 0.7:
            self.place(room, "ArmChair", shapes.armchair(rng), "wall")
        side = self.place(room, "SideTable", shapes.side_table(rng), "wall")
        if rng.random() < 0.5:
            self._lamp_on(side, (0.1, 0.05, 0))
        if rng.random() < 0.7:
            self.place(room, "FloorLamp", shapes.floor_lamp(rng), "wall")
        self.place(room, "Shelf", shapes.shelf(rng), "wall")
        if rng.random() < 0.5:
            self.place(room, "GarbageCan", shapes.garbage_can(rng), "wall")
        if not room.carpeted and rng.random() < 0.6:
            self.rug(room)

    def bedroom(self, room: Room) -> None:
        rng = self.rng
        self.place(room, "Bed", shapes.bed(rng), "wall", tries=80)
        side = self.place(room, "SideTable", shapes.side_table(rng), "wall")
        self._lamp_on(side, (0.1, 0.05, 0))
        self.place(room, "Dresser", shapes.dresser(rng), "wall")
        desk = self.place(room, "Desk", shapes.desk(rng), "wall") if rng.random() < 0.7 else None
        if desk is not None and rng.random() < 0.6:
            self._lamp_on(desk, (-desk.model.extent[0] / 2 + 0.15, 0.1, 0))
        if rng.random() < 0.4:
            self.place(room, "FloorLamp", shapes.floor_lamp(rng), "wall")
        if rng.random() < 0.5:
            self.place(room, "Shelf", shapes.shelf(rng), "wall")
        if rng.random() < 0.5:
            self.place(room, "GarbageCan", shapes.garbage_can(rng), "wall")
        if rng.random() < 0.3:
            self.place(room, "ArmChair", shapes.armchair(rng), "wall")
        if not room.carpeted and rng.random() < 0.5:
            self.rug(room)

    def bathroom(self, room: Room) -> None:
        rng = self.rng
        self.counter_run(room, rng.choice([["sink", "cabinet"], ["cabinet", "sink"], ["sink"]]), [], bathroom=True)
        self.place(room, "Toilet", shapes.toilet(rng), "wall")
        x0, y0, x1, y1 = room.rect
        if min(x1 - x0, y1 - y0) >= 2.4:
            self.place(room, "Bathtub", shapes.bathtub(rng), "wall")
        self.place(room, "GarbageCan", shapes.garbage_can(rng), "wall")
        if rng.random() < 0.5:
            self.place(room, "Shelf", shapes.shelf(rng), "wall")

    def rug(self, room: Room) -> None:
        rng = self.rng
        x0, y0, x1, y1 = room.rect
        w, d = _q(rng.uniform(1.5, min(3.0, x1 - x0 - 1.0))), _q(rng.uniform(1.2, min(2.5, y1 - y0 - 1.0)))
        if w <= 0.5 or d <= 0.5:
            return
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        color = jitter(rng, rng.choice(CARPET_COLORS), 0.05)
        rug = self.add("Carpet", room.index, cx, cy, 0.0, 0.0, Model([box(0, 0, 0, w, d, 0.008, color, roughness=1.0)], (w, d, 0.008)))
        self.layout.rugs.append(rug.iid)

    # -- objects -------------------------------------------------------------------------

    def populate(self, room: Room) -> None:
        rng = self.rng
        receptacles = [i for i in self.instances.values() if i.room == room.index and i.model.slots
                       and i.category not in ("Floor", "Carpet", "Wall")]
        if not receptacles:
            return
        present = {r.category for r in receptacles}
        candidates = [o for o, where in OBJECT_RECEPTACLES.items() if present.intersection(where)]
        area = (room.rect[2] - room.rect[0]) * (room.rect[3] - room.rect[1])
        count = int(min(len(candidates) * 1.5, rng.randint(6, 9) + area / 4))
        placed: list[Instance] = []
        for _ in range(count):
            category = rng.choice(candidates)
            model = shapes.OBJECT_SHAPES[category](rng)
            allowed = OBJECT_RECEPTACLES[category]
            hosts = [r for r in receptacles if r.category in allowed]
            hosts += [p for p in placed if p.category in allowed and p.category in MOVABLE_RECEPTACLES
                      and self.instances[p.parent].category not in MOVABLE_RECEPTACLES]
            rng.shuffle(hosts)
            for host in hosts:
                slot = self.free_slot(host, model)
                if slot is not None:
                    inst = self.put(category, model, host, slot)
                    placed.append(inst)
                    break

    def occupied(self, host: Instance) -> set[int]:
        return {i.slot for i in self.instances.values() if i.parent == host.iid and i.slot is not None}

    def free_slot(self, host: Instance, model: Model) -> int | None:
        taken = self.occupied(host)
        options = [k for k, s in enumerate(host.model.slots) if k not in taken and s.fits(model.extent)]
        return self.rng.choice(options) if options else None

    def put(self, category: str, model: Model, host: Instance, slot: int) -> Instance:
        x, y, z = local_to_world(host, host.model.slots[slot].pos)
        yaw = host.yaw + self.rng.choice([0.0, 30.0, 90.0, 150.0, 180.0, -60.0, -90.0])
        return self.add(category, host.room, x, y, z, yaw, model, parent=host.iid, slot=slot)


def generate(seed: int, n_rooms: int, object_seed: int | None = None) -> Layout:
    """The apartment of ``seed`` with ``n_rooms`` rooms (1–4); ``object_seed`` (default: the
    layout seed) draws the objects, so one layout can hold many placements."""
    if not 1 <= n_rooms <= 4:
        raise ValueError(f"n_rooms must be 1..4, got {n_rooms}")
    return _Builder(seed, n_rooms, seed if object_seed is None else object_seed).build()

