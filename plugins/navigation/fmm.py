"""The `fmm` local planner: Fast Marching distance on the semantic map, one move at a time.

Per call: crop the map to a window around the agent and the goal, dilate the obstacles, free
the visited cells and the agent's own cell, block the collision strips recorded where a
MoveAhead failed, run ``skfmm.travel_time`` from the goal cells with obstacles masked (slower
near obstacles, so paths keep clear of furniture), then pick
the move that descends the distance field the most: for every heading the agent can reach with
rotation steps, the landing cell one move ahead (its straight segment must be free). The chosen
heading is the current one -> ``MoveAhead``; another -> the rotation towards it. A goal not
connected to the agent, or no progress for several calls, is reported as ``unreachable``.

The FMM is the costly part. When a call's FMM inputs (the free cells, the targets and the slow
band of the window) are bit for bit those of one of the last few calls, as after a turn that
showed nothing new inside the window, the distance field is taken from that call
(``reuse_field``): the same inputs give the same field, so the moves do not change.

Nor does the march go further than the move needs (``band_margin``): the field is marched up to
the agent's value on the previous call plus a margin (``skfmm``'s ``narrow``). Fast Marching
freezes cells one by one off a heap, and a narrow band stops the same sequence of operations
early, so every cell it froze has the value the whole march gives it. The move choice reads only
cells within a few cells of the agent (the landing cells one move ahead, the steepest descent's
neighbours); when one of them that is free was not frozen, the window is marched everywhere
before choosing.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass, field

import cv2
import numpy as np
import skfmm

from step_framework.stages import BuildContext, StageBase
from step_framework.types import (
    BaseAction,
    Episode,
    LocalPlan,
    NavigationGoal,
    Observation,
    SemanticMap,
)

from .params import FmmParams

#: How many distance fields of recent calls are kept for reuse.
FIELD_CACHE_SIZE = 4


@dataclass
class _Field:
    """The distance field of one call, on a window of the map."""

    dist: np.ndarray  # float, cells; inf where unreachable or masked
    free: np.ndarray  # bool
    goal_region: np.ndarray  # bool, where the goal counts as reached
    clearance: np.ndarray  # metres from each cell to the nearest obstacle or bumped cell
    offset: tuple[int, int]  # (row, col) of the window's corner in the map
    targets: np.ndarray  # bool, the cells the march starts from
    slow: np.ndarray | None  # bool, the slow band, if any
    band: float = 0.0  # travel time up to which ``dist`` was marched; 0: everywhere


class _Raster:
    """The map cells of a growing list of world points, kept between calls: each point is binned
    once, a window is a crop (the same cells as binning every point into the window)."""

    def __init__(self) -> None:
        self._key: tuple | None = None
        self._cells = np.zeros((0, 0), dtype=bool)
        self._done = 0

    def window(self, semantic_map: SemanticMap, points: list[tuple[float, float]], window: tuple[slice, slice]) -> np.ndarray:
        shape = semantic_map.grid.shape[1:]
        key = (semantic_map.origin, semantic_map.resolution, shape)
        if key != self._key or len(points) < self._done:
            self._key, self._cells, self._done = key, np.zeros(shape, dtype=bool), 0
        if len(points) > self._done:
            pts = np.asarray(points[self._done:], dtype=np.float64)
            cols = np.floor((pts[:, 0] - semantic_map.origin[0]) / semantic_map.resolution).astype(int)
            rows = np.floor((pts[:, 1] - semantic_map.origin[1]) / semantic_map.resolution).astype(int)
            keep = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
            self._cells[rows[keep], cols[keep]] = True
            self._done = len(points)
        return self._cells[window].copy()


@dataclass
class _EpisodeState:
    collisions: list[tuple[float, float]] = field(default_factory=list)  # world points blocked
    visited: list[tuple[float, float]] = field(default_factory=list)
    carrying: list[tuple[float, float]] = field(default_factory=list)  # where it stood holding something
    last_action: str | None = None
    last_step: int = -1
    last_pose: tuple[float, float] | None = None
    goal_key: tuple | None = None
    best_distance: float = math.inf  # field value at the agent on the previous call
    no_progress: int = 0
    fields: OrderedDict[bytes, tuple[np.ndarray, float]] = field(default_factory=OrderedDict)  # inputs' digest -> (field, band)
    rasters: dict[str, _Raster] = field(default_factory=lambda: {"collisions": _Raster(), "visited": _Raster(),
                                                                 "carrying": _Raster()})


def _disk(radius: int) -> np.ndarray:
    size = 2 * radius + 1
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))


def _as_uint8(mask: np.ndarray) -> np.ndarray:
    """A bool mask as 0/1 bytes (a view when it can be)."""
    return mask.view(np.uint8) if mask.dtype == bool and mask.flags.c_contiguous else mask.astype(np.uint8)


def _dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    if radius <= 0:
        return mask.astype(bool)
    return cv2.dilate(_as_uint8(mask), _disk(radius)).view(bool)  # 0/1 in, 0/1 out


def _geodesic_dilate(seed: np.ndarray, passable: np.ndarray, radius: int) -> np.ndarray:
    """Cells within about ``radius`` steps of ``seed`` without crossing non-``passable`` cells
    (a category goal is not reached through a wall). Alternating cross and square steps
    approximate a Euclidean disk."""
    out = seed.astype(np.uint8)
    keep = passable.astype(np.uint8)
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    square = np.ones((3, 3), np.uint8)
    for i in range(radius):
        out = cv2.dilate(out, square if i % 2 else cross) & keep
    return out.astype(bool)


def _bounds(mask: np.ndarray) -> tuple[int, int, int, int]:
    """First and last row, first and last column holding a True cell of a non-empty ``mask``."""
    x, y, w, h = cv2.boundingRect(_as_uint8(mask))
    return y, y + h - 1, x, x + w - 1


def _grown_box(mask: np.ndarray, margin: int) -> tuple[slice, slice]:
    """The bounding box of a non-empty ``mask``'s True cells grown by ``margin``, inside the array."""
    r0, r1, c0, c1 = _bounds(mask)
    return (slice(max(r0 - margin, 0), min(r1 + margin + 1, mask.shape[0])),
            slice(max(c0 - margin, 0), min(c1 + margin + 1, mask.shape[1])))


def _angle_diff(a: float, b: float) -> float:
    """Signed smallest difference a - b in degrees, in (-180, 180]."""
    d = (a - b + 180.0) % 360.0 - 180.0
    return 180.0 if d == -180.0 else d


class FmmLocalPlanner(StageBase):
    """Local planner on the semantic map with the Fast Marching Method (scikit-fmm)."""

    def __init__(self, params: FmmParams, rotation_step_deg: float = 90.0) -> None:
        self.params = params
        self.rotation_step_deg = params.rotation_step_deg or rotation_step_deg
        self._state = _EpisodeState()

    # -- life cycle ----------------------------------------------------------------------

    def reset(self, episode: Episode) -> None:
        self._state = _EpisodeState()

    @property
    def collision_points(self) -> list[tuple[float, float]]:
        """World points blocked by failed moves in this episode."""
        return list(self._state.collisions)

    # -- bookkeeping of the previous move --------------------------------------------------

    def _record(self, observation: Observation) -> None:
        s = self._state
        pose = observation.pose
        here = (pose.x, pose.y)
        if not s.visited or math.dist(s.visited[-1], here) > 1e-6:
            s.visited.append(here)
        if observation.held_object is not None and (not s.carrying or math.dist(s.carrying[-1], here) > 1e-6):
            s.carrying.append(here)
        follows_our_move = s.last_action == BaseAction.MOVE_AHEAD.value and observation.step == s.last_step + 1
        didnt_move = s.last_pose is not None and math.dist(s.last_pose, here) < 0.5 * self.params.move_step_m
        if follows_our_move and not observation.last_action_success and didnt_move:
            self._add_collision(pose.x, pose.y, pose.heading_deg)

    def _add_collision(self, x: float, y: float, heading_deg: float) -> None:
        p = self.params
        h = math.radians(heading_deg)
        fx, fy = math.cos(h), math.sin(h)
        lx, ly = -fy, fx
        spacing = 0.02
        depth_start = max(p.move_step_m - p.collision_depth_m, 0.05)
        for d in np.arange(depth_start, p.move_step_m + 1e-9, spacing):
            for w in np.arange(-p.collision_width_m / 2, p.collision_width_m / 2 + 1e-9, spacing):
                self._state.collisions.append((x + d * fx + w * lx, y + d * fy + w * ly))

    # -- masks -----------------------------------------------------------------------------

    def _goal_cells(
        self, semantic_map: SemanticMap, goal: NavigationGoal
    ) -> tuple[np.ndarray | None, float, str]:
        """Cells the goal is made of (map-sized bool), its tolerance in metres, or a reason."""
        shape = semantic_map.grid.shape[1:]
        cells = np.zeros(shape, dtype=bool)
        if goal.point is not None:
            row, col = semantic_map.world_to_cell(*goal.point)
            if not (0 <= row < shape[0] and 0 <= col < shape[1]):
                return None, 0.0, f"goal point ({goal.point[0]:.2f}, {goal.point[1]:.2f}) is outside the map"
            cells[row, col] = True
            return cells, max(goal.tolerance_m, self.params.point_tolerance_m), ""
        if goal.category is not None:
            channel = semantic_map.category_channel(goal.category)
            if channel is None or not channel.any():
                return None, 0.0, f"{goal.category} is not on the map yet"
            return channel.astype(bool), max(goal.tolerance_m, self.params.category_tolerance_m), ""
        return None, 0.0, "navigation goal has neither a point nor a category"

    def _window(
        self, semantic_map: SemanticMap, goal_cells: np.ndarray, agent: tuple[int, int], scale: float
    ) -> tuple[slice, slice]:
        """The bounding box of agent and goal, grown by ``scale`` × the crop margin."""
        h, w = goal_cells.shape
        if not math.isfinite(scale):
            return slice(0, h), slice(0, w)
        top, bottom, left, right = _bounds(goal_cells)
        margin = int(math.ceil(scale * self.params.crop_margin_m / semantic_map.resolution))
        r0 = max(min(top, agent[0]) - margin, 0)
        r1 = min(max(bottom, agent[0]) + margin + 1, h)
        c0 = max(min(left, agent[1]) - margin, 0)
        c1 = min(max(right, agent[1]) + margin + 1, w)
        return slice(r0, r1), slice(c0, c1)

    def _rasterize(self, semantic_map: SemanticMap, which: str, window: tuple[slice, slice]) -> np.ndarray:
        """The window's cells holding one of this episode's ``which`` points (a fresh array)."""
        return self._state.rasters[which].window(semantic_map, getattr(self._state, which), window)

    def _field(
        self,
        semantic_map: SemanticMap,
        goal_cells: np.ndarray,
        tolerance_m: float,
        agent: tuple[int, int],
        window: tuple[slice, slice],
        category: bool = False,
        band: float = 0.0,
    ) -> _Field:
        p = self.params
        rs, cs = window
        res = semantic_map.resolution
        obstacle = np.asarray(semantic_map.obstacle[rs, cs]).astype(bool)
        if p.held_object_clearance_m > 0 and self._state.carrying:
            # A carried object hangs in front of the camera and is mapped as an obstacle wherever
            # the agent went with it: do not trust obstacles that close to where it stood.
            carried = self._rasterize(semantic_map, "carrying", window)
            obstacle &= ~_dilate(carried, int(round(p.held_object_clearance_m / semantic_map.resolution)))
        bumped = self._rasterize(semantic_map, "collisions", window)
        blocked = obstacle | bumped  # what the agent bumped into is an obstacle too
        free = ~_dilate(blocked, p.dilation_cells)
        visited = self._rasterize(semantic_map, "visited", window)
        if semantic_map.visited is not None and semantic_map.visited.shape == goal_cells.shape:
            visited |= np.asarray(semantic_map.visited[rs, cs]).astype(bool)
        free |= visited
        free &= ~bumped
        # The agent stands where it is: its own cells are free, and around it only what it
        # actually sees or bumped into blocks (not the dilation), so it can always step away.
        ar, ac = agent[0] - rs.start, agent[1] - cs.start
        r = max(p.dilation_cells, p.agent_radius_cells)
        r0, c0 = max(ar - r, 0), max(ac - r, 0)
        around = (slice(r0, ar + r + 1), slice(c0, ac + r + 1))
        free[around] |= ~blocked[around]
        r = p.agent_radius_cells
        free[max(ar - r, 0) : ar + r + 1, max(ac - r, 0) : ac + r + 1] = True

        goal_local = goal_cells[rs, cs]
        tol_cells = max(int(round(tolerance_m / res)), 0)
        if category:
            # Grow over furniture (an apple on a table is reached from beside the table) but not
            # through walls, which are obstacles no category channel claims. The growth reaches at
            # most tol_cells from the goal's cells: it runs on their bounding box grown by that.
            gr, gc = _grown_box(goal_local, tol_cells + 1)
            seed = goal_local[gr, gc]
            # max > 0 is any(), about a quarter faster on the uint8 channels
            labelled = (np.asarray(semantic_map.grid[2:, rs.start + gr.start:rs.start + gr.stop,
                                                     cs.start + gc.start:cs.start + gc.stop]).max(axis=0) > 0
                        if semantic_map.grid.shape[0] > 2 else seed)
            goal_region = np.zeros_like(goal_local)
            goal_region[gr, gc] = _geodesic_dilate(seed, ~obstacle[gr, gc] | labelled | seed, tol_cells)
        else:  # a disk of tol_cells around the point, drawn on its own box
            gr, gc = _grown_box(goal_local, tol_cells + 1)
            goal_region = np.zeros_like(goal_local)
            goal_region[gr, gc] = _dilate(goal_local[gr, gc], tol_cells)
        targets = goal_region & free
        if not targets.any():
            # The goal lies inside dilated obstacles: aim at its own cells instead.
            targets = goal_local.copy()
            free |= targets
        # Cells just outside the dilation are slow: paths keep clear of furniture when they can.
        slow = _dilate(blocked, p.dilation_cells + p.slow_band_cells) if p.slow_band_cells > 0 else None
        dist, marched = self._distance(free, targets, slow, band)
        clearance = cv2.distanceTransform(_as_uint8(~blocked), cv2.DIST_L2, 5) * semantic_map.resolution
        return _Field(dist, free, goal_region, clearance, (rs.start, cs.start), targets, slow, marched)

    def _distance(
        self, free: np.ndarray, targets: np.ndarray, slow: np.ndarray | None, band: float = 0.0
    ) -> tuple[np.ndarray, float]:
        """Travel time (cells) from ``targets`` over the ``free`` cells, slower on ``slow`` ones; inf
        elsewhere, and beyond ``band`` when it is not 0; with the band it was marched to. Taken from
        a recent call with the same inputs when ``reuse_field`` is on and that call marched at least
        as far."""
        key = None
        if self.params.reuse_field:
            digest = hashlib.blake2b(repr(free.shape).encode(), digest_size=16)
            for mask in (free, targets, slow):
                digest.update(b"-" if mask is None else np.packbits(mask).tobytes())
            key = digest.digest()
            cached = self._state.fields.get(key)
            if cached is not None and (cached[1] == 0.0 or 0.0 < band <= cached[1]):
                self._state.fields.move_to_end(key)
                return cached
        phi = np.ones(free.shape, dtype=np.float64)
        phi[targets] = 0.0
        speed = np.ones(free.shape, dtype=np.float64)
        if slow is not None:
            speed[slow] = self.params.slow_speed
        # a narrow band stops the one march early: every cell it reaches has its full-march value
        dist = skfmm.travel_time(np.ma.MaskedArray(phi, ~free), speed, dx=1.0, narrow=band)
        dist = np.ma.filled(dist, np.inf).astype(np.float64, copy=False)  # one copy at most
        dist[targets] = 0.0
        dist[~free] = np.inf
        if key is not None:
            dist.setflags(write=False)  # shared with later calls
            fields = self._state.fields
            fields[key] = (dist, band)
            fields.move_to_end(key)
            while len(fields) > FIELD_CACHE_SIZE:
                fields.popitem(last=False)
        return dist, band

    def _read_radius(self, resolution: float) -> int:
        """How far (cells, each axis) from the agent's cell the move choice reads the field: the
        landing cells one move ahead and the steepest descent with its neighbours."""
        return max(int(math.ceil(self.params.move_step_m / resolution)) + 1, self.params.lookahead_cells + 1)

    def _marched_enough(self, f: _Field, local: tuple[int, int], resolution: float) -> _Field:
        """``f`` when its march reached every free cell the move choice can read, else ``f`` marched
        everywhere (the same values where both reached, more cells)."""
        if not f.band:
            return f
        r = self._read_radius(resolution)
        box = (slice(max(local[0] - r, 0), local[0] + r + 1), slice(max(local[1] - r, 0), local[1] + r + 1))
        if bool(np.all(np.isfinite(f.dist[box]) | ~f.free[box])):
            return f
        dist, marched = self._distance(f.free, f.targets, f.slow)
        return dataclasses.replace(f, dist=dist, band=marched)

    # -- choosing the move -------------------------------------------------------------------

    def _landing_distance(
        self, f: _Field, semantic_map: SemanticMap, x: float, y: float, heading: float, clearance_m: float
    ) -> float:
        """Distance-field value one move ahead along ``heading``; inf if the segment is blocked or
        its middle or end is closer than ``clearance_m`` to an obstacle."""
        h = math.radians(heading)
        step = self.params.move_step_m
        n = max(int(math.ceil(step / (semantic_map.resolution * 0.5))), 2)
        value = math.inf
        for i in range(1, n + 1):
            t = step * i / n
            row, col = semantic_map.world_to_cell(x + t * math.cos(h), y + t * math.sin(h))
            lr, lc = row - f.offset[0], col - f.offset[1]
            if not (0 <= lr < f.dist.shape[0] and 0 <= lc < f.dist.shape[1]) or not f.free[lr, lc]:
                return math.inf
            if (i == n or 2 * i == n) and f.clearance[lr, lc] < clearance_m:
                return math.inf
            value = float(f.dist[lr, lc])
        return value

    def _short_term_goal(self, f: _Field, start: tuple[int, int]) -> tuple[int, int]:
        """Follow the steepest descent of the field for ``lookahead_cells`` cells."""
        r, c = start
        for _ in range(self.params.lookahead_cells):
            best = (f.dist[r, c], r, c)
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < f.dist.shape[0] and 0 <= cc < f.dist.shape[1] and f.dist[rr, cc] < best[0]:
                        best = (f.dist[rr, cc], rr, cc)
            if (best[1], best[2]) == (r, c):
                break
            r, c = best[1], best[2]
        return r, c

    def _choose(self, f: _Field, semantic_map: SemanticMap, observation: Observation, here: float) -> tuple[str | None, bool]:
        """The next action (None: every move is blocked) and whether it descends the field."""
        p = self.params
        pose = observation.pose
        agent = semantic_map.world_to_cell(pose.x, pose.y)
        local = (agent[0] - f.offset[0], agent[1] - f.offset[1])
        sr, sc = self._short_term_goal(f, local)
        sx, sy = semantic_map.cell_to_world(sr + f.offset[0], sc + f.offset[1])
        bearing = math.degrees(math.atan2(sy - pose.y, sx - pose.x))
        turns_per_side = int(round(180.0 / self.rotation_step_deg))
        candidates: list[tuple[float, int, float, int]] = []  # (landing, |turns|, off-bearing, signed turns)
        for clearance in (p.move_clearance_m, 0.0):  # relaxed only when no move keeps the clearance
            for k in range(-turns_per_side, turns_per_side + 1):
                heading = pose.heading_deg + k * self.rotation_step_deg
                landing = self._landing_distance(f, semantic_map, pose.x, pose.y, heading, clearance)
                if math.isfinite(landing):
                    candidates.append((round(landing, 6), abs(k), abs(_angle_diff(heading, bearing)), k))
            if candidates:
                break
        if not candidates:
            return None, False
        # Prefer a move that descends; in a pocket (the descent runs diagonally between lattice
        # moves) take the least bad free move — the no-progress count ends any dithering.
        descending = [c for c in candidates if c[0] < here - 1e-6]
        _, _, _, k = min(descending or candidates)
        if k == 0:
            return BaseAction.MOVE_AHEAD.value, bool(descending)
        return (BaseAction.ROTATE_LEFT.value if k > 0 else BaseAction.ROTATE_RIGHT.value), bool(descending)

    # -- the protocol method -----------------------------------------------------------------

    def plan(self, semantic_map: SemanticMap, goal: NavigationGoal, observation: Observation) -> LocalPlan:
        """The next low-level move towards ``goal`` on ``semantic_map``."""
        s = self._state
        self._record(observation)
        plan = self._plan(semantic_map, goal, observation)
        s.last_action = plan.action if plan.status == "move" else None
        s.last_step = observation.step
        s.last_pose = (observation.pose.x, observation.pose.y)
        return plan

    def _plan(self, semantic_map: SemanticMap, goal: NavigationGoal, observation: Observation) -> LocalPlan:
        s = self._state
        res = semantic_map.resolution
        pose = observation.pose
        goal_cells, tolerance_m, reason = self._goal_cells(semantic_map, goal)
        if goal_cells is None:
            return LocalPlan("unreachable", message=reason)
        if goal.point is not None and math.dist(goal.point, (pose.x, pose.y)) <= tolerance_m:
            return LocalPlan("reached", distance_m=math.dist(goal.point, (pose.x, pose.y)))
        agent = semantic_map.world_to_cell(pose.x, pose.y)
        h, w = goal_cells.shape
        if not (0 <= agent[0] < h and 0 <= agent[1] < w):
            return LocalPlan("unreachable", message="the agent is outside the map")

        key = (goal.point, goal.category)
        if key != s.goal_key:
            s.goal_key, s.best_distance, s.no_progress = key, math.inf, 0

        # Grow the window until the agent is connected to the goal (or the whole map is used).
        band = s.best_distance + self.params.band_margin if self.params.band_margin and math.isfinite(s.best_distance) else 0.0
        for scale in (1.0, 3.0, math.inf):
            window = self._window(semantic_map, goal_cells, agent, scale)
            f = self._field(semantic_map, goal_cells, tolerance_m, agent, window, goal.category is not None, band)
            local = (agent[0] - f.offset[0], agent[1] - f.offset[1])
            f = self._marched_enough(f, local, res)
            whole = window == (slice(0, h), slice(0, w))
            if math.isfinite(f.dist[local]) or whole:
                break
        here = float(f.dist[local])
        what = self._describe(goal)
        if f.goal_region[local]:
            return LocalPlan("reached", distance_m=0.0)
        if not math.isfinite(here):
            return LocalPlan("unreachable", message=f"no path to {what}: it is walled off on the current map")

        # Rotations and detours after a collision do not shorten the path; a long run of them does not end.
        if here < s.best_distance - 1e-6:
            s.no_progress = 0
        else:
            s.no_progress += 1
        s.best_distance = here
        if s.no_progress >= self.params.max_no_progress:
            return LocalPlan(
                "unreachable",
                distance_m=here * res,
                message=f"stuck {here * res:.2f} m from {what}: no progress in {s.no_progress} moves",
            )
        action, descends = self._choose(f, semantic_map, observation, here)
        if not descends and here * res <= tolerance_m + self.params.move_step_m / 2:
            return LocalPlan("reached", distance_m=here * res)  # as close as the move lattice gets
        if action is None:
            return LocalPlan(
                "unreachable",
                distance_m=here * res,
                message=f"every move towards {what} ({here * res:.2f} m away) is blocked",
            )
        return LocalPlan("move", action=action, distance_m=here * res)

    @staticmethod
    def _describe(goal: NavigationGoal) -> str:
        if goal.category is not None:
            return goal.category
        assert goal.point is not None
        return f"point ({goal.point[0]:.2f}, {goal.point[1]:.2f})"


def build(params: FmmParams, context: BuildContext) -> FmmLocalPlanner:
    """Factory registered as local_planner ``fmm``; the rotation step defaults to the one the
    environment makes public (``context.environment_settings``), else 90°."""
    return FmmLocalPlanner(params, float(context.environment_settings.get("rotate_step_deg") or 90.0))
