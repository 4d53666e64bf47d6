"""Ground-truth top-down images and occupancy of a layout (for debugging and for tests)."""

from __future__ import annotations

import hashlib
import math

import numpy as np

from .layout import GRID, Instance, Layout, Rect, local_to_world

# Objects are drawn as dots, furniture and fixtures as their world bounding rectangles.
_STRUCTURE = ("Floor", "Carpet", "Wall")


def category_color(category: str) -> tuple[int, int, int]:
    """A stable colour per category name."""
    digest = hashlib.md5(category.encode()).digest()
    return int(60 + digest[0] % 180), int(60 + digest[1] % 180), int(60 + digest[2] % 180)


def instance_rect(inst: Instance) -> Rect:
    """World x/y bounding rectangle of an instance's model."""
    w, d, _ = inst.model.extent
    corners = [local_to_world(inst, (sx * w / 2, sy * d / 2, 0.0)) for sx in (-1, 1) for sy in (-1, 1)]
    xs, ys = [c[0] for c in corners], [c[1] for c in corners]
    return min(xs), min(ys), max(xs), max(ys)


def occupancy(layout: Layout, resolution: float, origin: tuple[float, float], shape: tuple[int, int]) -> np.ndarray:
    """Bool (rows, cols) grid, row = y and col = x: True where walls or furniture block the agent
    body. Cell (r, c) covers x in [ox + c·res, ox + (c+1)·res) and y likewise."""
    rows, cols = shape
    blocked = np.zeros(shape, dtype=bool)
    for x0, y0, x1, y1 in layout.obstacles():
        c0 = int(math.floor((x0 - origin[0]) / resolution))
        c1 = int(math.ceil((x1 - origin[0]) / resolution))
        r0 = int(math.floor((y0 - origin[1]) / resolution))
        r1 = int(math.ceil((y1 - origin[1]) / resolution))
        blocked[max(r0, 0): max(min(r1, rows), 0), max(c0, 0): max(min(c1, cols), 0)] = True
    return blocked


def render(layout: Layout, px_per_m: int = 40, agent: tuple[float, float, float] | None = None,
           labels: bool = True, path: list[tuple[float, float]] | None = None) -> np.ndarray:
    """An RGB top-down image (north = +y up). ``agent`` is (x, y, heading_deg)."""
    import cv2

    x0, y0, x1, y1 = layout.bounds
    margin = 0.3
    width = int((x1 - x0 + 2 * margin) * px_per_m)
    height = int((y1 - y0 + 2 * margin) * px_per_m)
    image = np.full((height, width, 3), 40, dtype=np.uint8)

    def px(x: float, y: float) -> tuple[int, int]:
        return int(round((x - x0 + margin) * px_per_m)), int(round(height - (y - y0 + margin) * px_per_m))

    def fill(rect: Rect, color: tuple[int, int, int]) -> None:
        a, b = px(rect[0], rect[3]), px(rect[2], rect[1])
        cv2.rectangle(image, a, b, color, thickness=-1)

    for room in layout.rooms:
        fill(room.rect, tuple(int(255 * c) for c in room.floor_color))
    for iid in layout.rugs:
        fill(instance_rect(layout.instances[iid]), tuple(int(255 * c) for c in layout.instances[iid].model.parts[0].color))
    for door in layout.doors:
        fill(door, (200, 200, 200))
    free = layout.free_lattice()
    for r, c in zip(*np.nonzero(free)):
        cv2.circle(image, px(c * GRID, r * GRID), 1, (255, 255, 255), -1)
    for rect, _ in layout.walls:
        fill(rect, (20, 20, 20))
    furniture = [i for i in layout.instances.values() if i.category not in _STRUCTURE and i.footprint is not None]
    fixtures = [i for i in layout.instances.values() if i.category not in _STRUCTURE and i.footprint is None
                and i.slot is None and i.iid not in layout.rugs]
    objects = [i for i in layout.instances.values() if i.slot is not None]
    for inst in furniture + fixtures:
        rect = instance_rect(inst)
        fill(rect, category_color(inst.category))
        a, b = px(rect[0], rect[3]), px(rect[2], rect[1])
        cv2.rectangle(image, a, b, (0, 0, 0), 1)
    for inst in objects:
        cv2.circle(image, px(inst.x, inst.y), max(2, px_per_m // 12), category_color(inst.category), -1)
        cv2.circle(image, px(inst.x, inst.y), max(2, px_per_m // 12), (0, 0, 0), 1)
    if labels:
        for inst in furniture:
            u, v = px(inst.x, inst.y)
            cv2.putText(image, inst.category, (u - 20, v), cv2.FONT_HERSHEY_SIMPLEX, 0.3, (0, 0, 0), 1, cv2.LINE_AA)
    if path:
        pts = np.array([px(x, y) for x, y in path], dtype=np.int32)
        cv2.polylines(image, [pts], False, (255, 0, 255), 2)
    if agent is not None:
        ax, ay, heading = agent
        u, v = px(ax, ay)
        tip = px(ax + 0.35 * math.cos(math.radians(heading)), ay + 0.35 * math.sin(math.radians(heading)))
        cv2.circle(image, (u, v), px_per_m // 6, (255, 0, 0), -1)
        cv2.arrowedLine(image, (u, v), tip, (255, 0, 0), 2, tipLength=0.4)
    return image
