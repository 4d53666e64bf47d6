"""Force-directed placement of map labels, with a final pass that guarantees no overlaps.

Boxes start just above their anchors. Each iteration pushes overlapping pairs apart along the
axis of least overlap, pushes boxes off the keep-out boxes (the agent), pulls every box back
towards its anchor with a spring and keeps it inside the image. A final greedy pass in
priority order keeps a box where the forces left it if it is free; otherwise it tries
positions on growing rings around the anchor, and drops the label only when no free place
exists (the highest-priority labels are placed first, so they are never the ones dropped).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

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
    lo, hi = half, np.array([width, height]) - half
    offset = np.stack([np.zeros(n), -(half[:, 1] + 3.0)], axis=1)
    pos = np.clip(anchors + offset, lo, np.maximum(lo, hi))
    fixed = np.array([((b[0] + b[2]) / 2, (b[1] + b[3]) / 2, (b[2] - b[0]) / 2, (b[3] - b[1]) / 2) for b in keep_out])
    for _ in range(iterations):
        delta = pos[:, None, :] - pos[None, :, :]  # i − j
        reach = half[:, None, :] + half[None, :, :]
        over = reach - np.abs(delta)
        hit = (over[..., 0] > 0) & (over[..., 1] > 0)
        np.fill_diagonal(hit, False)
        push = np.zeros_like(pos)
        if hit.any():
            axis_x = over[..., 0] < over[..., 1]
            sign = np.where(delta >= 0, 1.0, -1.0)
            # identical centres: break the tie by index so the pair separates
            tie = (delta == 0) & hit[..., None]
            sign = np.where(tie, np.where(np.arange(n)[:, None, None] > np.arange(n)[None, :, None], 1.0, -1.0), sign)
            px = np.where(hit & axis_x, over[..., 0] * sign[..., 0] / 2, 0.0).sum(axis=1)
            py = np.where(hit & ~axis_x, over[..., 1] * sign[..., 1] / 2, 0.0).sum(axis=1)
            push += np.stack([px, py], axis=1)
        if len(fixed):
            d = pos[:, None, :] - fixed[None, :, :2]
            reach_f = half[:, None, :] + fixed[None, :, 2:]
            over_f = reach_f - np.abs(d)
            hit_f = (over_f[..., 0] > 0) & (over_f[..., 1] > 0)
            if hit_f.any():
                axis_x = over_f[..., 0] < over_f[..., 1]
                sign = np.where(d >= 0, 1.0, -1.0)
                px = np.where(hit_f & axis_x, over_f[..., 0] * sign[..., 0], 0.0).sum(axis=1)
                py = np.where(hit_f & ~axis_x, over_f[..., 1] * sign[..., 1], 0.0).sum(axis=1)
                push += np.stack([px, py], axis=1)
        if not push.any():
            break  # no overlaps left: the final pass keeps these spots
        spring = 0.05 * (anchors + offset - pos)
        pos = np.clip(pos + push + spring, lo, np.maximum(lo, hi))
    return _final_pass(anchors, half, pos, (width, height), keep_out, gap)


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
        for centres in _candidate_rings(pos[i], anchors[i], hh, reach):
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
        m = gap / 2.0  # the stored boxes carry half the gap on each side; the returned ones do not
        out.append((float(found[0] + m), float(found[1] + m), float(found[2] - m), float(found[3] - m)))
    return out


def _candidate_rings(start: np.ndarray, anchor: np.ndarray, hh: float, reach: float):
    """Candidate box centres: the force layout's spot, above/below the anchor, then rings."""
    yield np.array([[start[0], start[1]], [anchor[0], anchor[1] - hh - 3.0], [anchor[0], anchor[1] + hh + 3.0]])
    radius = 6.0
    while radius <= reach:
        steps = max(8, int(2 * math.pi * radius / 6.0))
        a = 2 * math.pi * np.arange(steps) / steps - math.pi / 2
        yield np.stack([anchor[0] + radius * np.cos(a), anchor[1] + radius * np.sin(a)], axis=1)
        radius = radius * 1.25 + 6.0
