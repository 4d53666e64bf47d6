"""The ``asm`` map renderer: the Annotated Semantic Map G_t = R(A(K_dila(M_t), I)) (eq. 3).

1. ``K_dila``: obstacle cells are dilated by a disc of radius δ (``dilation_m``).
2. ``A``: one category wins each cell. Ranks, lowest to highest: coarse categories
   (receptacles, furniture: ``coarse_categories``), other (fine-grained) categories, coarse focus
   categories, fine focus categories; a category cell is drawn over obstacle and free space.
   With ``focus_only`` (Object Filtering) only focus categories are drawn.
3. ``R``: a square window of ``window_m`` around the agent is drawn at ``image_px`` pixels —
   with Heading Normalization the agent's heading points up, otherwise world +y is up — with
   the trajectory, the agent as a red arrow, category colours, a legend panel on the right, and
   one label per region (at most three per category, focus first, then larger regions) placed
   by :func:`~step_plugins.perception.labels.place_labels`.

``RenderedMap.world_to_pixel`` is the exact affine used for drawing: pixel centres sit at
integer (u, v), and a world point maps to the pixel it is drawn in.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from step_framework.stages import BuildContext, StageBase
from step_framework.types import Episode, GridStamp, MapLabel, RenderedMap, SemanticMap

from . import palette
from .labels import place_labels
from .params import AsmParams

#: codes of the label image before colouring; category channel c gets CATEGORY + c
UNEXPLORED, FREE, OBSTACLE, CATEGORY = 0, 1, 2, 3
REGIONS_PER_CATEGORY = 3
#: How many legend panels a renderer keeps (keyed by their entries).
LEGEND_CACHE_SIZE = 8
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def world_to_pixel_affine(
    agent_xy: tuple[float, float], heading_deg: float, window_m: float, image_px: int, normalize: bool
) -> np.ndarray:
    """3×3 affine (x, y, 1) → (u, v, 1): agent at the image centre, heading up if ``normalize``."""
    k = image_px / window_m
    centre = (image_px - 1) / 2.0
    phi = math.radians(90.0 - heading_deg) if normalize else 0.0
    c, s = math.cos(phi), math.sin(phi)
    linear = np.array([[k * c, -k * s], [-k * s, -k * c]])  # diag(1, −1) · k · R(φ)
    a = np.eye(3)
    a[:2, :2] = linear
    a[:2, 2] = np.array([centre, centre]) - linear @ np.asarray(agent_xy, dtype=np.float64)
    return a


def _nonzero(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.nonzero`` of a 2-D mask (rows, then columns, in row-major order), through OpenCV."""
    points = cv2.findNonZero(mask.view(np.uint8) if mask.dtype == bool else mask)
    if points is None:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    points = points.reshape(-1, 2).astype(np.intp)
    return points[:, 1], points[:, 0]


@dataclass(frozen=True)
class _LastRender:
    """The last render and what it was made from: the grid (:class:`GridStamp`) and the rest
    (:meth:`key_of`)."""

    stamp: GridStamp
    key: tuple
    rendered: RenderedMap

    @staticmethod
    def key_of(m: SemanticMap, focus: Sequence[str], trajectory: bool) -> tuple:
        """Everything a render reads but the grid's cells."""
        return (m.categories, m.resolution, m.origin, m.agent_pose, tuple(focus),
                tuple(m.trajectory) if trajectory else ())

    def copy(self) -> RenderedMap:
        """The render again, in arrays and a list of its own (a caller may draw on its image)."""
        r = self.rendered
        return dataclasses.replace(r, image=r.image.copy(), labels=list(r.labels), world_to_pixel=r.world_to_pixel.copy())


class AsmRenderer(StageBase):
    """Renders a :class:`SemanticMap` into the image the planner sees."""

    def __init__(self, params: AsmParams, coarse: Collection[str] = ()) -> None:
        """``coarse``: the categories finer ones win a cell over (``params.coarse_categories``
        when set)."""
        self.params = params
        self._coarse = frozenset(params.coarse_categories or coarse)
        self._colour_key: tuple[str, ...] | None = None
        self._lut = np.zeros((CATEGORY, 3), dtype=np.uint8)
        self._packed_lut = np.zeros(CATEGORY, dtype="<u4")  # the colours as little-endian RGBA words
        self._colour_tuples: list[tuple[int, int, int]] = []  # the colours as cv2 drawing takes them
        self._font_scale = 0.36 * params.image_px / 480.0
        self._thickness = 1
        self._text_sizes: dict[str, tuple[tuple[int, int], int]] = {}
        self._panels: dict[tuple, np.ndarray] = {}  # legend panels by their size and entries, oldest first
        self._last: _LastRender | None = None

    def reset(self, episode: Episode | None = None) -> None:
        self._last = None  # a new episode's map is a new grid; do not hold the old one

    # -- colours -----------------------------------------------------------------------

    def colours(self, categories: tuple[str, ...]) -> np.ndarray:
        """Colour lookup table indexed by label code (fixed classes, then the categories)."""
        if categories != self._colour_key:
            lut = np.zeros((CATEGORY + len(categories), 3), dtype=np.uint8)
            lut[UNEXPLORED], lut[FREE], lut[OBSTACLE] = palette.UNEXPLORED, palette.FREE, palette.OBSTACLE
            lut[CATEGORY:] = palette.category_colours(len(categories))
            self._lut, self._colour_key = lut, categories
            self._packed_lut = np.concatenate([lut, np.zeros((len(lut), 1), np.uint8)], axis=1).view("<u4").ravel()
            self._colour_tuples = [tuple(c) for c in lut.tolist()]
        return self._lut

    def _colour_image(self, codes: np.ndarray) -> np.ndarray:
        """The RGB image of label codes: one word lookup per pixel, then RGBA to RGB (about 3×
        faster than a lookup of three bytes per pixel)."""
        words = np.take(self._packed_lut, codes)
        return cv2.cvtColor(words.view(np.uint8).reshape(*codes.shape, 4), cv2.COLOR_RGBA2RGB)

    # -- eq. 3 -------------------------------------------------------------------------

    def _ranks(self, categories: tuple[str, ...], focus: Sequence[str]) -> np.ndarray:
        """Aggregate rank per channel (0 = not drawn); unique, higher wins a shared cell."""
        focus_set = set(focus)
        n = len(categories)
        ranks = np.zeros(n, dtype=np.int64)
        for i, name in enumerate(categories):
            fine = name not in self._coarse
            if name in focus_set:
                level = 2 + int(fine)
            elif self.params.focus_only:
                continue
            else:
                level = int(fine)
            ranks[i] = level * n + i + 1
        return ranks

    def _codes(self, m: SemanticMap, rows: slice, cols: slice, focus: Sequence[str]) -> np.ndarray:
        """Label codes of a crop of the map: dilation, then the goal-aware aggregate."""
        p = self.params
        explored = m.grid[SemanticMap.EXPLORED, rows, cols]
        obstacle = m.grid[SemanticMap.OBSTACLE, rows, cols]
        code = np.where(explored > 0, FREE, UNEXPLORED).astype(np.uint16)
        radius = int(round(p.dilation_m / m.resolution))
        if radius > 0:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
            obstacle = cv2.dilate(np.ascontiguousarray(obstacle), kernel)
        code[obstacle > 0] = OBSTACLE
        ranks = self._ranks(m.categories, focus)
        # the highest rank among a cell's categories wins it: paint the channels in rising rank
        # order, each over the ones before (ranks are unique); empty channels are skipped
        for channel in np.argsort(ranks, kind="stable"):
            if ranks[channel] == 0:
                continue
            layer = m.grid[2 + channel, rows, cols]
            if not cv2.hasNonZero(layer):
                continue
            points = cv2.findNonZero(layer).reshape(-1, 2)  # (x, y) of the channel's cells
            code[points[:, 1], points[:, 0]] = CATEGORY + channel
        return code

    def render(self, semantic_map: SemanticMap, focus: Sequence[str] = ()) -> RenderedMap:
        """The map image with its labels. A render's inputs are the map (grid, categories,
        geometry, pose, trajectory) and ``focus``: when they are those of the last render, the
        grid known unchanged by its ``revision``, that render is given again (a copy)."""
        stamp, key = semantic_map.stamp(), _LastRender.key_of(semantic_map, focus, self.params.trajectory)
        last = self._last
        if last is not None and last.stamp.matches(semantic_map) and last.key == key:
            return last.copy()
        rendered = self._render(semantic_map, focus)
        self._last = _LastRender(stamp, key, rendered) if stamp is not None else None
        return rendered

    def _render(self, semantic_map: SemanticMap, focus: Sequence[str]) -> RenderedMap:
        p = self.params
        m = semantic_map
        pose = m.agent_pose
        size = p.image_px
        a = world_to_pixel_affine((pose.x, pose.y), pose.heading_deg, p.window_m, size, p.heading_normalization)

        # crop every map cell the (possibly rotated) window can touch
        half = p.window_m / 2 * (math.sqrt(2) if p.heading_normalization else 1.0) + m.resolution
        r0, c0 = m.world_to_cell(pose.x - half, pose.y - half)
        r1, c1 = m.world_to_cell(pose.x + half, pose.y + half)
        rows_n, cols_n = m.grid.shape[1:]
        r0, c0 = max(r0, 0), max(c0, 0)
        r1, c1 = min(r1 + 1, rows_n), min(c1 + 1, cols_n)
        self.colours(m.categories)
        if r1 > r0 and c1 > c0:
            # shrink to the explored part of the crop (every mapped cell is explored), padded
            # so that dilation at its edge is unchanged
            seen = m.grid[SemanticMap.EXPLORED, r0:r1, c0:c1]
            seen_rows, seen_cols = np.flatnonzero(seen.any(axis=1)), np.flatnonzero(seen.any(axis=0))
            if seen_rows.size == 0:
                r1 = r0
            else:
                pad = int(round(p.dilation_m / m.resolution)) + 1
                r0, r1 = max(r0, r0 + seen_rows[0] - pad), min(r1, r0 + seen_rows[-1] + 1 + pad)
                c0, c1 = max(c0, c0 + seen_cols[0] - pad), min(c1, c0 + seen_cols[-1] + 1 + pad)
        if r1 <= r0 or c1 <= c0:
            codes = np.zeros((size, size), dtype=np.uint16)
        else:
            crop = self._codes(m, slice(r0, r1), slice(c0, c1), focus)
            res = m.resolution
            cell_to_world = np.array(
                [[res, 0, m.origin[0] + (c0 + 0.5) * res], [0, res, m.origin[1] + (r0 + 0.5) * res], [0, 0, 1]]
            )
            warp = (a @ cell_to_world)[:2]
            codes = cv2.warpAffine(crop, warp, (size, size), flags=cv2.INTER_NEAREST,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=UNEXPLORED)
        image = self._colour_image(codes)

        if p.trajectory and len(m.trajectory) > 1:
            pts = np.asarray(m.trajectory, dtype=np.float64) @ a[:2, :2].T + a[:2, 2]
            cv2.polylines(image, [np.rint(pts).astype(np.int32)], False, palette.TRAJECTORY,
                          max(1, size // 240), cv2.LINE_AA)
        agent_box = self._draw_agent(image, a, pose.heading_deg)
        labels = self._labels(image, codes, m, a, focus, agent_box)
        if p.legend:
            image = self._legend(image, codes, m, focus)
        return RenderedMap(image=image, labels=labels, world_to_pixel=a, heading_normalized=p.heading_normalization)

    # -- drawing -----------------------------------------------------------------------

    def _draw_agent(self, image: np.ndarray, a: np.ndarray, heading_deg: float) -> tuple[float, float, float, float]:
        size = image.shape[0]
        centre = np.array([(size - 1) / 2.0, (size - 1) / 2.0])
        h = math.radians(heading_deg)
        forward = a[:2, :2] @ np.array([math.cos(h), math.sin(h)])
        forward /= np.linalg.norm(forward)
        side = np.array([-forward[1], forward[0]])
        r = max(6.0, size / 48.0)
        tri = np.array([centre + forward * r, centre - forward * r * 0.6 + side * r * 0.7,
                        centre - forward * r * 0.6 - side * r * 0.7])
        cv2.fillConvexPoly(image, np.rint(tri).astype(np.int32), palette.AGENT, cv2.LINE_AA)
        return (centre[0] - r - 1, centre[1] - r - 1, centre[0] + r + 1, centre[1] + r + 1)

    def _text_size(self, name: str) -> tuple[tuple[int, int], int]:
        """``cv2.getTextSize`` of a label, kept per name (a run draws the same few names)."""
        size = self._text_sizes.get(name)
        if size is None:
            size = self._text_sizes[name] = cv2.getTextSize(name, _FONT, self._font_scale, self._thickness)
        return size

    def _regions(self, codes: np.ndarray, m: SemanticMap, a: np.ndarray, focus: Sequence[str]):
        """(priority key, category, anchor pixel, world point or None) per label, best first.

        A region is the set of one category's pixels inside one connected blob of category
        pixels (one connected-components pass for all categories); its anchor is the region's
        pixel nearest to the region's centroid, so a leader line always ends on the region.
        A focus category on the map always gets a label: a region too small for the sampled
        pass is found at full resolution, and one outside the window is anchored on the image
        border towards its nearest cell.
        """
        p = self.params
        if p.max_labels == 0:
            return []
        px_per_cell = abs(np.linalg.det(a[:2, :2])) ** 0.5 * m.resolution
        step = max(1, int(px_per_cell))
        small = codes[::step, ::step]
        is_category = (small >= CATEGORY).view(np.uint8)
        found = self._sampled_regions(small, is_category, step, px_per_cell, m, focus) if is_category.any() else []
        labelled = {f[1] for f in found}
        missing = [(i, name) for i, name in enumerate(focus) if name in m.categories and name not in labelled]
        for rank, name in missing:
            anchor_world = self._focus_anchor(codes, m, a, name)
            if anchor_world is not None:
                found.append(((0, rank, 0), name, anchor_world[0], anchor_world[1]))
        found.sort(key=lambda f: f[0])
        return found[: p.max_labels]

    def _focus_anchor(self, codes: np.ndarray, m: SemanticMap, a: np.ndarray, name: str):
        """Anchor pixel (and world point) of a focus category the sampled pass missed."""
        code = CATEGORY + m.categories.index(name)
        vs, us = _nonzero(codes == code)
        if vs.size:
            k = int(np.argmin((us - us.mean()) ** 2 + (vs - vs.mean()) ** 2))
            return (float(us[k]), float(vs[k])), None
        rows, cols = _nonzero(m.grid[2 + m.categories.index(name)])
        if not rows.size:
            return None
        pose = m.agent_pose
        xs = m.origin[0] + (cols + 0.5) * m.resolution
        ys = m.origin[1] + (rows + 0.5) * m.resolution
        k = int(np.argmin((xs - pose.x) ** 2 + (ys - pose.y) ** 2))
        u, v, _ = a @ np.array([xs[k], ys[k], 1.0])
        size = codes.shape[0]
        centre = (size - 1) / 2.0
        # walk from the centre towards the cell and stop 3 px inside the border
        reach = (centre - 3) / max(abs(u - centre), abs(v - centre), 1e-9)
        if reach < 1.0:
            u, v = centre + (u - centre) * reach, centre + (v - centre) * reach
        return (float(u), float(v)), (float(xs[k]), float(ys[k]))

    def _sampled_regions(
        self, small: np.ndarray, is_category: np.ndarray, step: int, px_per_cell: float, m: SemanticMap,
        focus: Sequence[str],
    ) -> list:
        p = self.params
        _, blobs = cv2.connectedComponents(is_category, connectivity=8)
        n_codes = len(m.categories) + CATEGORY
        where = np.flatnonzero(is_category.ravel())
        key = blobs.ravel()[where].astype(np.int64) * n_codes + small.ravel()[where]
        ys, xs = np.divmod(where, small.shape[1])
        counts = np.bincount(key)
        groups = np.flatnonzero(counts)  # (blob, code) pairs present
        area = counts[groups]
        cx = np.bincount(key, weights=xs)[groups] / area
        cy = np.bincount(key, weights=ys)[groups] / area
        min_area = max(1, int(p.min_region_cells * (px_per_cell / step) ** 2))
        focus_rank = {name: i for i, name in enumerate(focus)}
        candidates = []
        focus_codes = [CATEGORY + m.categories.index(f) for f in focus if f in m.categories]
        for g in np.flatnonzero((area >= min_area) | np.isin(groups % n_codes, focus_codes)):
            name = m.categories[int(groups[g] % n_codes) - CATEGORY]
            prio = (0 if name in focus_rank else 1, focus_rank.get(name, 0), -int(area[g]))
            candidates.append((prio, name, int(g)))
        candidates.sort(key=lambda c: c[0])
        chosen, per_category = [], {}
        for prio, name, g in candidates:
            if len(chosen) >= p.max_labels:
                break
            if per_category.get(name, 0) >= REGIONS_PER_CATEGORY:
                continue
            chosen.append((prio, name, g))
            per_category[name] = per_category.get(name, 0) + 1
        if not chosen:
            return []
        # each chosen region's anchor, all in one pass: its pixel nearest to its centroid, the
        # first in row-major order among equals (as argmin over the region's pixels gives it)
        picked = np.array([g for _, _, g in chosen])
        slot = np.full(counts.size, -1, dtype=np.intp)
        slot[groups[picked]] = np.arange(picked.size)
        region = slot[key]
        mine = np.flatnonzero(region >= 0)  # the chosen regions' pixels, in row-major order
        region = region[mine]
        d = (xs[mine] - cx[picked][region]) ** 2 + (ys[mine] - cy[picked][region]) ** 2
        nearest = np.full(picked.size, np.inf)
        np.minimum.at(nearest, region, d)
        ties = np.flatnonzero(d == nearest[region])
        first = np.full(picked.size, mine.size, dtype=np.intp)
        np.minimum.at(first, region[ties], ties)
        best = mine[first]
        # a sampled pixel: on the region
        return [(prio, name, (float(xs[k] * step), float(ys[k] * step)), None)
                for (prio, name, _), k in zip(chosen, best.tolist())]

    def _labels(
        self, image: np.ndarray, codes: np.ndarray, m: SemanticMap, a: np.ndarray, focus: Sequence[str],
        agent_box: tuple[float, float, float, float],
    ) -> list[MapLabel]:
        regions = self._regions(codes, m, a, focus)
        if not regions:
            return []
        sizes = []
        for _, name, _, _ in regions:
            (w, h), base = self._text_size(name)
            sizes.append((w + 6, h + base + 4))
        anchors = np.array([r[2] for r in regions], dtype=np.float64)
        boxes = place_labels(anchors, np.array(sizes, dtype=np.float64), (image.shape[1], image.shape[0]),
                             keep_out=[agent_box], iterations=self.params.layout_iterations)
        inverse = np.linalg.inv(a)
        labels: list[MapLabel] = []
        for (_, name, anchor, world_point), box in zip(regions, boxes):
            if box is None:
                continue
            colour = self._colour_tuples[CATEGORY + m.categories.index(name)]
            u0, v0, u1, v1 = (int(round(b)) for b in box)
            au, av = int(round(anchor[0])), int(round(anchor[1]))
            # leader line from the anchor to the nearest point of the box
            nu, nv = min(max(au, u0), u1), min(max(av, v0), v1)
            if (nu, nv) != (au, av):
                cv2.line(image, (au, av), (nu, nv), (30, 30, 30), 1, cv2.LINE_AA)
            cv2.circle(image, (au, av), 2, (30, 30, 30), -1)
            cv2.rectangle(image, (u0, v0), (u1 - 1, v1 - 1), (255, 255, 255), -1)
            cv2.rectangle(image, (u0, v0), (u1 - 1, v1 - 1), colour, 1)
            (_, h), base = self._text_size(name)
            cv2.putText(image, name, (u0 + 3, v0 + 2 + h), _FONT, self._font_scale, palette.TEXT,
                        self._thickness, cv2.LINE_AA)
            if world_point is None:
                world = inverse @ np.array([anchor[0], anchor[1], 1.0])
                world_point = (float(world[0]), float(world[1]))
            labels.append(MapLabel(name, (float(anchor[0]), float(anchor[1])),
                                   ((box[0] + box[2]) / 2, (box[1] + box[3]) / 2), tuple(box), world_point))
        return labels

    def _legend(
        self, image: np.ndarray, codes: np.ndarray, m: SemanticMap, focus: Sequence[str]
    ) -> np.ndarray:
        size = image.shape[0]
        present = np.flatnonzero(np.bincount(codes[::2, ::2].ravel(), minlength=CATEGORY)[CATEGORY:])
        names = [m.categories[i] for i in present]
        names += [f for f in focus if f not in names and (m.category_channel(f) is not None)
                  and m.category_channel(f).any()]
        focus_names = [f for f in focus if f in names]
        names = focus_names + sorted(n for n in names if n not in focus_names)
        entries = [("agent", palette.AGENT), ("trajectory", palette.TRAJECTORY), ("obstacle", palette.OBSTACLE),
                   ("free", palette.FREE)]
        entries += [(n, self._colour_tuples[CATEGORY + m.categories.index(n)]) for n in names]
        (_, th), base = cv2.getTextSize("Ag", _FONT, self._font_scale, 1)
        line = th + base + 5
        room = max(1, (size - 6) // line)
        if len(entries) > room:
            entries = entries[: room - 1] + [(f"+{len(entries) - room + 1} more", None)]
        key = (size, tuple((name + (" *" if name in focus_names else ""), colour) for name, colour in entries))
        panel = self._panels.get(key)
        if panel is None:  # drawn from its key alone; consecutive maps mostly show the same legend
            panel = self._panels[key] = self._legend_panel(size, key[1], th, base, line)
            while len(self._panels) > LEGEND_CACHE_SIZE:
                del self._panels[next(iter(self._panels))]
        return np.concatenate([image, panel], axis=1)

    def _legend_panel(
        self, size: int, entries: tuple[tuple[str, tuple[int, int, int] | None], ...], th: int, base: int, line: int
    ) -> np.ndarray:
        """The legend panel: one swatch and name per entry (no swatch where the colour is None)."""
        panel = np.full((size, self.params.legend_width_px, 3), 255, dtype=np.uint8)
        sw = th + base
        for i, (label, colour) in enumerate(entries):
            y = 4 + i * line
            if colour is not None:
                cv2.rectangle(panel, (4, y), (4 + sw, y + sw), colour, -1)
                cv2.rectangle(panel, (4, y), (4 + sw, y + sw), (60, 60, 60), 1)
            cv2.putText(panel, label, (8 + sw, y + th), _FONT, self._font_scale, palette.TEXT, 1, cv2.LINE_AA)
        panel[:, 0] = (160, 160, 160)
        panel.setflags(write=False)  # shared by the maps that show this legend
        return panel


def build(params: AsmParams, context: BuildContext) -> AsmRenderer:
    vocabulary = context.vocabulary()
    return AsmRenderer(params, vocabulary.large if vocabulary else ())
