"""Force-directed placement of map labels, with a final pass that guarantees no overlaps.

Boxes start just above their anchors. Each iteration pushes overlapping pairs apart along the
axis of least overlap (each box of a pair moves half the overlap; a box covering a keep-out
box, e.g. the agent, moves all of it), pulls every box back towards its anchor with a spring
and keeps it inside the image; it stops early once nothing overlaps. A final greedy pass in
priority order keeps a box where the forces left it if that place is free; otherwise it takes
the first free place on growing rings around the anchor, and drops the label only when no
free place exists (the highest-priority labels are placed first, so they are never dropped
for a lower-priority one).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator, Sequence

import numpy as np

Box = tuple[float, float, float, float]


def overlaps(a: Box, b: Box, margin: float = 0.0) -> bool:
    """Whether boxes ``(u0, v0, u1, v1)`` overlap (touching edges do not count)."""
    return a[0] < b[2] + margin and b[0] < a[2] + margin and a[1] < b[3] + margin and b[1] < a[3] + margin


def place_labels(
    anchors: np.ndarray,
    sizes: np.ndarray,
    bounds: tuple[float, float],
    keep_out: Sequence[Box] = (),
    iterations: int = 80,
    gap: float = 2.0,
) -> list[Box | None]:
    """Box per label (or None when it cannot be placed), in the order given (= priority).

    :param anchors: (N, 2) anchor pixels (u, v).
    :param sizes: (N, 2) box widths and heights.
    :param bounds: image width and height; boxes stay inside.
    :param keep_out: boxes no label may cover (e.g. around the agent).
    :param iterations: force iterations before the final pass.
    :param gap: minimum free space between two boxes, in pixels.
    """
    n = len(anchors)
    if n == 0:
        return []
    anchors = np.asarray(anchors, dtype=np.float64)
    half = np.asarray(sizes, dtype=np.float64) / 2.0 + gap / 2.0
    width, height = bounds
    lo, hi = half, np.maximum(half, np.array([width, height]) - half)
    target = anchors + np.stack([np.zeros(n), -(half[:, 1] + 3.0)], axis=1)
    pos = np.clip(target, lo, hi)
    if iterations > 0:
        pos = _relax(pos, half, target, keep_out, lo, hi, iterations)
    return _final_pass(anchors, half, pos, (width, height), keep_out, gap)


def _relax(pos, half, target, keep_out, lo, hi, iterations) -> np.ndarray:
    n = len(pos)
    fixed = np.array([((b[0] + b[2]) / 2, (b[1] + b[3]) / 2, (b[2] - b[0]) / 2, (b[3] - b[1]) / 2)
                      for b in keep_out]).reshape(-1, 4)
    all_half = np.vstack([half, fixed[:, 2:]])
    reach = half[:, None, :] + all_half[None, :, :]  # n × (n + k) × 2
    # a movable pair shares the push; a keep-out box does not move, so the label takes it all
    share = np.concatenate([np.full(n, 0.5), np.ones(len(fixed))])[None, :]
    # identical centres: break the tie by index so that the pair separates
    tie_sign = np.where(np.arange(n)[:, None] >= np.arange(n + len(fixed))[None, :], 1.0, -1.0)
    not_self = ~np.eye(n, n + len(fixed), dtype=bool)
    centres = np.vstack([pos, fixed[:, :2]])
    for i in range(iterations):
        if i:  # the spring acts before the overlaps are resolved, so a pass ends resolved
            pos = np.clip(pos + 0.05 * (target - pos), lo, hi)
        centres[:n] = pos
        delta = pos[:, None, :] - centres[None, :, :]
        over = reach - np.abs(delta)
        hit = (over[..., 0] > 0) & (over[..., 1] > 0) & not_self
        if not hit.any():
            break
        along_x = over[..., 0] < over[..., 1]
        sign = np.where(delta > 0, 1.0, np.where(delta < 0, -1.0, tie_sign[..., None]))
        amount = np.where(hit, share, 0.0)
        # resolve a little past touching, so rounding cannot leave a hair-thin overlap
        push_x = (amount * along_x * (over[..., 0] + 0.1) * sign[..., 0]).sum(axis=1)
        push_y = (amount * ~along_x * (over[..., 1] + 0.1) * sign[..., 1]).sum(axis=1)
        pos = np.clip(pos + np.stack([push_x, push_y], axis=1), lo, hi)
    return pos


def _final_pass(
    anchors: np.ndarray,
    half: np.ndarray,
    pos: np.ndarray,
    bounds: tuple[float, float],
    keep_out: Sequence[Box],
    gap: float,
) -> list[Box | None]:
    width, height = bounds
    placed = np.array(list(keep_out), dtype=np.float64).reshape(-1, 4)
    out: list[Box | None] = []
    reach = math.hypot(width, height)
    for i in range(len(anchors)):
        hw, hh = half[i]
        if 2 * hw > width or 2 * hh > height:
            out.append(None)
            continue
        found: np.ndarray | None = None
        # the force layout's spot, or just above / below the anchor (plain Python: fast)
        boxes_py = placed.tolist()
        for cu, cv in ((pos[i, 0], pos[i, 1]), (anchors[i, 0], anchors[i, 1] - hh - 3.0),
                       (anchors[i, 0], anchors[i, 1] + hh + 3.0)):
            cu = min(max(float(cu), hw), width - hw)
            cv = min(max(float(cv), hh), height - hh)
            box = (cu - hw, cv - hh, cu + hw, cv + hh)
            if not any(overlaps(box, other) for other in boxes_py):
                found = np.array(box)
                break
        for centres in () if found is not None else _rings_by_batch(anchors[i], reach):
            cu = np.clip(centres[:, 0], hw, width - hw)
            cv = np.clip(centres[:, 1], hh, height - hh)
            boxes = np.stack([cu - hw, cv - hh, cu + hw, cv + hh], axis=1)
            clash = (
                (boxes[:, None, 0] < placed[None, :, 2])
                & (placed[None, :, 0] < boxes[:, None, 2])
                & (boxes[:, None, 1] < placed[None, :, 3])
                & (placed[None, :, 1] < boxes[:, None, 3])
            ).any(axis=1)
            free = np.flatnonzero(~clash)
            if free.size:
                found = boxes[free[0]]
                break
        if found is None:
            out.append(None)
            continue
        placed = np.vstack([placed, found[None, :]])
        m = gap / 2.0  # stored boxes carry half the gap on each side; the returned ones do not
        out.append((float(found[0] + m), float(found[1] + m), float(found[2] - m), float(found[3] - m)))
    return out


def _rings(anchor: np.ndarray, r_from: float, r_to: float) -> np.ndarray:
    """Points on rings around ``anchor`` with radii r_from, …, < r_to, about 6 px apart."""
    dx, dy = _ring_offsets(r_from, r_to)
    if not dx.size:
        return np.zeros((0, 2))
    return np.stack([anchor[0] + dx, anchor[1] + dy], axis=1)


@functools.lru_cache(maxsize=64)
def _ring_offsets(r_from: float, r_to: float) -> tuple[np.ndarray, np.ndarray]:
    """The offsets of :func:`_rings`' points from the anchor (the same for every anchor)."""
    dx, dy = [], []
    radius = r_from
    while radius < r_to:
        steps = max(8, int(2 * math.pi * radius / 6.0))
        a = 2 * math.pi * np.arange(steps) / steps - math.pi / 2
        dx.append(radius * np.cos(a))
        dy.append(radius * np.sin(a))
        radius = radius * 1.25 + 6.0
    out = (np.concatenate(dx), np.concatenate(dy)) if dx else (np.zeros(0), np.zeros(0))
    for offsets in out:
        offsets.setflags(write=False)  # shared by every call
    return out


def _rings_by_batch(anchor: np.ndarray, reach: float) -> Iterator[np.ndarray]:
    """Candidate box centres on rings around the anchor, in batches of growing radius."""
    r = 6.0
    for r_to in (60.0, 200.0, reach + 1.0):
        ring = _rings(anchor, r, r_to)
        if len(ring):
            yield ring
        while r < r_to:
            r = r * 1.25 + 6.0
