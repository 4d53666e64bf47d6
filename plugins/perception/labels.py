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
    # Axis first: every (2, n, m) array holds the x pairs then the y pairs, so that a push sums
    # one contiguous row per box (the summation order of a row does not depend on the layout).
    n = len(pos)
    fixed = np.array([((b[0] + b[2]) / 2, (b[1] + b[3]) / 2, (b[2] - b[0]) / 2, (b[3] - b[1]) / 2)
                      for b in keep_out]).reshape(-1, 4)
    m = n + len(fixed)
    all_half = np.vstack([half, fixed[:, 2:]]).T
    reach = half.T[:, :, None] + all_half[:, None, :]  # 2 × n × m
    # a movable pair shares the push; a keep-out box does not move, so the label takes it all
    share = np.concatenate([np.full(n, 0.5), np.ones(len(fixed))])
    # identical centres: break the tie by index so that the pair separates
    tie_share = np.where(np.arange(n)[:, None] >= np.arange(m)[None, :], 1.0, -1.0) * share
    not_self = ~np.eye(n, m, dtype=bool)
    centres = np.vstack([pos, fixed[:, :2]]).T.copy()  # 2 × m
    pos, target, lo, hi = (np.ascontiguousarray(a.T) for a in (pos, target, lo, hi))  # 2 × n
    pushed = np.empty((2, n, m), dtype=bool)  # [0]: pairs pushed along x, [1]: along y
    for i in range(iterations):
        if i:  # the spring acts before the overlaps are resolved, so a pass ends resolved
            pos = np.minimum(np.maximum(pos + 0.05 * (target - pos), lo), hi)
        centres[:, :n] = pos
        delta = pos[:, :, None] - centres[:, None, :]
        over = reach - np.abs(delta)
        hit = (np.minimum(over[0], over[1]) > 0) & not_self
        if not hit.any():
            break
        along_x = over[0] < over[1]
        np.logical_and(hit, along_x, out=pushed[0])
        np.greater(hit, along_x, out=pushed[1])  # hit and not along x
        # the push of a pair: sign × share × (overlap + 0.1), resolving a little past touching so
        # that rounding cannot leave a hair-thin overlap (sign and share are exact factors)
        signed = np.where(delta == 0, tie_share, np.copysign(share, delta))
        push = np.where(pushed, signed, 0.0)
        push *= over + 0.1
        pos = np.minimum(np.maximum(pos + np.add.reduce(push, axis=2), lo), hi)
    return np.ascontiguousarray(pos.T)


def _final_pass(
    anchors: np.ndarray,
    half: np.ndarray,
    pos: np.ndarray,
    bounds: tuple[float, float],
    keep_out: Sequence[Box],
    gap: float,
) -> list[Box | None]:
    width, height = bounds
    placed = [tuple(float(x) for x in box) for box in keep_out]  # the boxes taken, plain Python: fast
    out: list[Box | None] = []
    reach = math.hypot(width, height)
    anchor_list, pos_list = anchors.tolist(), pos.tolist()
    for i, (hw, hh) in enumerate(half.tolist()):
        if 2 * hw > width or 2 * hh > height:
            out.append(None)
            continue
        found: Box | None = None
        # the force layout's spot, or just above / below the anchor
        (au, av), (pu, pv) = anchor_list[i], pos_list[i]
        for cu, cv in ((pu, pv), (au, av - hh - 3.0), (au, av + hh + 3.0)):
            cu = min(max(cu, hw), width - hw)
            cv = min(max(cv, hh), height - hh)
            u0, v0, u1, v1 = box = (cu - hw, cv - hh, cu + hw, cv + hh)
            if not any(u0 < o[2] and o[0] < u1 and v0 < o[3] and o[1] < v1 for o in placed):
                found = box
                break
        taken = None if found is not None else np.array(placed, dtype=np.float64).reshape(-1, 4)
        for us, vs in () if found is not None else _rings_by_batch(anchor_list[i], reach):
            cu = np.clip(us, hw, width - hw)
            cv = np.clip(vs, hh, height - hh)
            u0, v0, u1, v1 = (cu - hw)[:, None], (cv - hh)[:, None], (cu + hw)[:, None], (cv + hh)[:, None]
            clash = ((u0 < taken[:, 2]) & (taken[:, 0] < u1) & (v0 < taken[:, 3]) & (taken[:, 1] < v1)).any(axis=1)
            first = int(clash.argmin())  # the first free place, if any
            if not clash[first]:
                found = (float(u0[first, 0]), float(v0[first, 0]), float(u1[first, 0]), float(v1[first, 0]))
                break
        if found is None:
            out.append(None)
            continue
        placed.append(found)
        m = gap / 2.0  # stored boxes carry half the gap on each side; the returned ones do not
        out.append((found[0] + m, found[1] + m, found[2] - m, found[3] - m))
    return out


def _rings(anchor: tuple[float, float], r_from: float, r_to: float) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of points on rings around ``anchor`` with radii r_from, …, < r_to, about 6 px apart."""
    dx, dy = _ring_offsets(r_from, r_to)
    return anchor[0] + dx, anchor[1] + dy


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


def _rings_by_batch(anchor: tuple[float, float], reach: float) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Candidate box centres (u, v) on rings around the anchor, in batches of growing radius."""
    r = 6.0
    for r_to in (60.0, 200.0, reach + 1.0):
        us, vs = _rings(anchor, r, r_to)
        if us.size:
            yield us, vs
        while r < r_to:
            r = r * 1.25 + 6.0
