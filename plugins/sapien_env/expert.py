"""The privileged expert: shortest action sequences on the ground-truth navigation lattice.

Navigation is a breadth-first search over (lattice point, heading) states with the agent's own
actions (MoveAhead along the four axis headings, RotateLeft/Right); interaction poses are the
states (plus a camera pitch) from which the target is within reach and geometrically visible
(its sample points project into the image and no wall or furniture box blocks the ray). The
cheapest pose by action count wins. The expert is closed-loop: before each interaction it checks
the rendered segmentation, and a pose whose render does not show the target is black-listed and
the next best one is tried.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from step_framework.types import SUBGOAL_INTERACTIONS, Action

from .camera import intrinsics
from .layout import GRID, Layout
from .tasks import OBJECTNAV_SUCCESS_M, objectnav_reached
from .params import PITCH_RANGE, PITCH_STEP
from .world import World, reach_distance

MAX_REPLANS = 10
_DIRS = {0: (0, 1), 90: (1, 0), 180: (0, -1), 270: (-1, 0)}  # heading -> (d_row, d_col)


@dataclass(frozen=True)
class CameraSpec:
    width: int
    height: int
    hfov_deg: float
    eye_height: float


def _part_box(part, inst_x: float, inst_y: float, inst_z: float, yaw_deg: float,
              pivot: tuple[float, float] = (0.0, 0.0), turn_deg: float = 0.0, slide: float = 0.0):
    """World (lo, hi) of one part; ``turn_deg`` about ``pivot`` (local) and ``slide`` along
    local -y model an articulation's moving link."""
    if part.shape == "box":
        hx, hy, hz = (v / 2 for v in part.size)
    elif part.shape == "sphere":
        hx = hy = hz = part.size[0]
    else:
        r, half = part.size[0], part.size[1] / 2
        hx, hy, hz = {"x": (half, r, r), "y": (r, half, r), "z": (r, r, half)}[part.axis]
    px, py, pz = part.pos
    if turn_deg:
        t = math.radians(turn_deg)
        dx, dy = px - pivot[0], py - pivot[1]
        px, py = pivot[0] + math.cos(t) * dx - math.sin(t) * dy, pivot[1] + math.sin(t) * dx + math.cos(t) * dy
    py -= slide
    a = math.radians(yaw_deg + turn_deg)
    c, s = math.cos(a), math.sin(a)
    ay = math.radians(yaw_deg)
    wx = inst_x + math.cos(ay) * px - math.sin(ay) * py
    wy = inst_y + math.sin(ay) * px + math.cos(ay) * py
    ex, ey = abs(c) * hx + abs(s) * hy, abs(s) * hx + abs(c) * hy
    sx, sy, sz = (min(0.01, 0.3 * e) for e in (ex, ey, hz))  # shrink a little, never inside out
    return (wx - ex + sx, wy - ey + sy, inst_z + pz - hz + sz), (wx + ex - sx, wy + ey - sy, inst_z + pz + hz - sz)


def occluder_boxes(layout: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World boxes (lo, hi, owner iid) of walls and the static parts of furniture and fixtures."""
    lows, highs, owners = [], [], []
    for (x0, y0, x1, y1), _ in layout.walls:
        lows.append((x0, y0, 0.0))
        highs.append((x1, y1, 2.5))
        owners.append(-1)
    for inst in layout.instances.values():
        if inst.slot is not None or inst.iid in layout.rugs or not inst.model.parts:
            continue
        for part in inst.model.parts:
            if part.link == "body":
                lo, hi = _part_box(part, inst.x, inst.y, inst.z, inst.yaw)
                lows.append(lo)
                highs.append(hi)
                owners.append(inst.iid)
    return np.array(lows), np.array(highs), np.array(owners)


def moving_boxes(world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes of the doors and drawers at their current joint positions."""
    lows, highs, owners = [], [], []
    for iid in world.is_open:
        inst = world.inst(iid)
        joint = inst.model.joint
        if joint is None:
            continue
        q = world.joint_q(iid)
        for part in inst.model.parts:
            if part.link != joint.link:
                continue
            if joint.kind == "revolute":
                lo, hi = _part_box(part, inst.x, inst.y, inst.z, inst.yaw, joint.origin[:2], math.degrees(q))
            else:
                lo, hi = _part_box(part, inst.x, inst.y, inst.z, inst.yaw, slide=q)
            lows.append(lo)
            highs.append(hi)
            owners.append(iid)
    return np.array(lows).reshape(-1, 3), np.array(highs).reshape(-1, 3), np.array(owners, dtype=int)


def container_boxes(world: World, iids: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes of the movable containers (bowls, pots, boxes...) that hold any of ``iids``."""
    lows, highs, owners = [], [], []
    for iid in iids:
        parent = world.receptacle_of(iid)
        while parent is not None and parent in world.objects:
            x, y, z, yaw = world.pose(parent)
            for part in world.inst(parent).model.parts:
                lo, hi = _part_box(part, x, y, z, yaw)
                lows.append(lo)
                highs.append(hi)
                owners.append(parent)
            parent = world.receptacle_of(parent)
    return np.array(lows).reshape(-1, 3), np.array(highs).reshape(-1, 3), np.array(owners, dtype=int)


def rays_blocked(origins: np.ndarray, targets: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """For R rays (origin -> target) and B boxes: bool R×B, True where the box cuts the segment."""
    d = targets - origins
    d = np.where(np.abs(d) < 1e-9, 1e-9, d)
    inv = 1.0 / d
    t1 = (lo[None, :, :] - origins[:, None, :]) * inv[:, None, :]
    t2 = (hi[None, :, :] - origins[:, None, :]) * inv[:, None, :]
    tmin = np.minimum(t1, t2).max(axis=2)
    tmax = np.maximum(t1, t2).min(axis=2)
    return (tmax >= np.maximum(tmin, 0.0)) & (tmin < 0.97)


def boxes_meet(lo: np.ndarray, hi: np.ndarray, low: np.ndarray, high: np.ndarray, margin: float = 1e-6) -> np.ndarray:
    """Bool per box (rows of ``lo``, ``hi``): whether it meets the box ``low``-``high`` grown by
    ``margin``. A segment inside that box is cut only by a box that meets it (``rays_blocked``
    tilts a direction by at most 1e-9 where it is nearly parallel to an axis)."""
    return ((lo <= high + margin) & (hi >= low - margin)).all(axis=1)


#: The moves of the navigation graph, in the order the search tries them (its ties go to the first).
MOVES = ("RotateLeft", "RotateRight", "MoveAhead")


@dataclass(frozen=True)
class Paths:
    """A breadth-first search's tree over flat states ``(row * cols + col) * k + heading``:
    ``parent[s]`` is the state ``s`` was reached from (-1 for the start and the unreached),
    ``move[s]`` the index in :data:`MOVES` of the move that reached it."""

    cols: int
    k: int
    parent: list[int]
    move: list[int]

    def flat(self, state: tuple[int, int, int]) -> int:
        return (state[0] * self.cols + state[1]) * self.k + state[2]


class NavGraph:
    """Breadth-first search over (row, col, heading index) states of a layout's free lattice.

    The lattice is fixed for an episode, so each state's successors are found once, as flat
    indices; a search is then a loop over plain lists. Its ties go the way a first-in-first-out
    search that tries :data:`MOVES` in order sends them (the first state to reach another is its
    parent), so the paths are those of the plain search over tuples this replaces."""

    def __init__(self, layout: Layout, rotate_step: float, free: np.ndarray | None = None) -> None:
        self.free = layout.free_lattice() if free is None else free
        self.k = int(round(360.0 / rotate_step))
        self.step = rotate_step
        self._successors = self._moves()

    def _moves(self) -> tuple[list[int], list[int], list[int]]:
        """Per flat state, the state each of :data:`MOVES` leads to (-1: MoveAhead is blocked)."""
        rows, cols = self.free.shape
        k = self.k
        flat = np.arange(rows * cols * k)
        heading, cell = flat % k, flat // k
        left = cell * k + (heading + 1) % k
        right = cell * k + (heading - 1) % k
        ahead = np.full(flat.size, -1)
        row, col = cell // cols, cell % cols
        for index in range(k):
            step = _DIRS.get(int(round(index * self.step)) % 360)
            if step is None:
                continue
            mine = heading == index
            nr, nc = row[mine] + step[0], col[mine] + step[1]
            inside = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
            open_ = np.zeros(nr.size, dtype=bool)
            open_[inside] = self.free[nr[inside], nc[inside]]
            ahead[mine] = np.where(open_, (nr * cols + nc) * k + index, -1)
        return left.tolist(), right.tolist(), ahead.tolist()

    def state_of(self, x: float, y: float, heading: float) -> tuple[int, int, int]:
        return int(round(y / GRID)), int(round(x / GRID)), int(round(heading / self.step)) % self.k

    def bfs(self, start: tuple[int, int, int]) -> tuple[np.ndarray, Paths]:
        """The number of moves from ``start`` to every state (-1: unreachable), and the paths."""
        rows, cols = self.free.shape
        left, right, ahead = self._successors
        n = len(left)
        dist, parent, move = [-1] * n, [-1] * n, [0] * n
        first = (start[0] * cols + start[1]) * self.k + start[2]
        dist[first] = 0
        queue = [first]
        for state in queue:  # appended to while it is read: first in, first out
            d = dist[state] + 1
            successor = left[state]  # the three moves in the order of MOVES, written out: the hot loop
            if dist[successor] < 0:
                dist[successor], parent[successor] = d, state
                queue.append(successor)
            successor = right[state]
            if dist[successor] < 0:
                dist[successor], parent[successor], move[successor] = d, state, 1
                queue.append(successor)
            successor = ahead[state]
            if successor >= 0 and dist[successor] < 0:
                dist[successor], parent[successor], move[successor] = d, state, 2
                queue.append(successor)
        return np.array(dist, dtype=np.int32).reshape(rows, cols, self.k), Paths(cols, self.k, parent, move)

    @staticmethod
    def actions_to(paths: Paths, start: tuple[int, int, int], goal: tuple[int, int, int]) -> list[str]:
        out: list[str] = []
        state, first = paths.flat(goal), paths.flat(start)
        while state != first:
            out.append(MOVES[paths.move[state]])
            state = paths.parent[state]
        return out[::-1]


def geodesic_to(layout: Layout, start: tuple[int, int], goal: np.ndarray) -> float | None:
    """Shortest 4-connected lattice path length (m) from ``start`` (row, col) to any goal cell."""
    free = layout.free_lattice()
    rows, cols = free.shape
    seen = np.zeros_like(free)
    queue = deque([(start, 0)])
    seen[start] = True
    while queue:
        (r, c), n = queue.popleft()
        if goal[r, c]:
            return n * GRID
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= nr < rows and 0 <= nc < cols and free[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                queue.append(((nr, nc), n + 1))
    return None


def within_of(world: World, iids: list[int], radius: float) -> np.ndarray:
    """Bool lattice grid: free points whose floor distance to any of ``iids`` is ≤ radius."""
    free = world.free_lattice()
    rows, cols = free.shape
    gx, gy = np.meshgrid(np.arange(cols) * GRID, np.arange(rows) * GRID)
    out = np.zeros_like(free)
    for iid in iids:
        lo, hi = world.aabb(iid)
        dx = np.maximum(np.maximum(lo[0] - gx, 0), gx - hi[0])
        dy = np.maximum(np.maximum(lo[1] - gy, 0), gy - hi[1])
        out |= np.hypot(dx, dy) <= radius
    return out & free


@dataclass
class Expert:
    """Closed-loop expert for one episode; :meth:`next_action` is None when the task is done."""

    world: World
    task_type: str
    subgoals: list[tuple[str, str | None, str | None]]
    subgoal_ids: list[int]
    camera: CameraSpec
    rotate_step: float
    index: int = 0
    queue: list[Action] = field(default_factory=list)
    blacklist: set[tuple[int, int, int, int]] = field(default_factory=set)
    pose_goal: tuple[int, int, int, float, int] | None = None
    replans: int = 0
    navigated: bool = False
    failed: str = ""
    _last: Action | None = None

    def __post_init__(self) -> None:
        self.graph = NavGraph(self.world.layout, self.rotate_step, self.world.free_lattice())
        self.k_matrix = intrinsics(self.camera.width, self.camera.height, self.camera.hfov_deg)
        self.lo, self.hi, self.owners = occluder_boxes(self.world.layout)

    # -- feedback ----------------------------------------------------------------------

    def notify(self, action: Action, success: bool) -> None:
        """Told after every environment step; a deviation or a failure drops the queued plan."""
        if self._last is None or action.name != self._last.name or not success:
            self.queue.clear()
        self._last = None

    # -- geometry ----------------------------------------------------------------------

    def _samples(self, iid: int) -> np.ndarray:
        lo, hi = self.world.aabb(iid)
        c = (lo + hi) / 2
        top = hi[2] - 0.01
        qx, qy = (hi[0] - lo[0]) / 4, (hi[1] - lo[1]) / 4
        pts = [c, (c[0], c[1], top)] + [(c[0] + sx * qx, c[1] + sy * qy, top) for sx in (-1, 1) for sy in (-1, 1)]
        return np.array(pts, dtype=float)

    def _pitches(self) -> list[float]:
        p0 = self.world.agent.pitch
        out = []
        for k in range(-8, 9):
            p = p0 + k * PITCH_STEP
            if PITCH_RANGE[0] - 1e-6 <= p <= PITCH_RANGE[1] + 1e-6:
                out.append(round(p, 6))
        return out

    def candidates(self, iids: list[int], objectnav: bool = False) -> list[tuple[int, int, int, float, int, int]]:
        """(row, col, heading index, pitch, visible samples, target) poses that see and reach a
        target (ObjectNav: that see it from within the success distance)."""
        w, cam = self.world, self.camera
        out = []
        pitches = np.array(self._pitches())
        cos_p = np.array([math.cos(math.radians(p)) for p in pitches])[:, None, None]
        sin_p = np.array([math.sin(math.radians(p)) for p in pitches])[:, None, None]
        mlo, mhi, mown = moving_boxes(w)
        clo, chi, cown = container_boxes(w, iids)
        lows, highs = np.concatenate([self.lo, mlo, clo]), np.concatenate([self.hi, mhi, chi])
        owners = np.concatenate([self.owners, mown, cown])
        headings = [k for k in range(self.graph.k) if int(round(k * self.rotate_step)) % 90 == 0]
        for iid in iids:
            lo, hi = w.aabb(iid)
            radius = OBJECTNAV_SUCCESS_M - 0.05 if objectnav else w.reach_m
            cells = np.argwhere(within_of(w, [iid], radius))
            if len(cells) == 0:
                continue
            eyes = np.stack([cells[:, 1] * GRID, cells[:, 0] * GRID, np.full(len(cells), cam.eye_height)], axis=1)
            if not objectnav:
                ok = reach_distance(lo, hi, eyes) <= w.reach_m - 0.05
                cells, eyes = cells[ok], eyes[ok]
                if len(cells) == 0:
                    continue
            samples = self._samples(iid)
            keep = owners != iid
            n, s = len(cells), len(samples)
            origins = np.repeat(eyes, s, axis=0)
            targets = np.tile(samples, (n, 1))
            # only a box that meets the rays' bounding box can cut one of them
            near = keep & boxes_meet(lows, highs, np.minimum(eyes.min(axis=0), samples.min(axis=0)),
                                     np.maximum(eyes.max(axis=0), samples.max(axis=0)))
            blocked = rays_blocked(origins, targets, lows[near], highs[near]).any(axis=1).reshape(n, s)
            rel = samples[None, :, :] - eyes[:, None, :]  # n × s × 3
            fx, cx, cy = self.k_matrix[0, 0], self.k_matrix[0, 2], self.k_matrix[1, 2]
            for k in headings:
                h = math.radians(k * self.rotate_step)
                fwd_h = rel[..., 0] * math.cos(h) + rel[..., 1] * math.sin(h)
                left = -rel[..., 0] * math.sin(h) + rel[..., 1] * math.cos(h)
                # every pitch at once (pitch × cell × sample), with the same products as one at a time
                z = fwd_h * cos_p - rel[..., 2] * sin_p
                up = fwd_h * sin_p + rel[..., 2] * cos_p
                with np.errstate(divide="ignore", invalid="ignore"):
                    u = cx - fx * left / z
                    v = cy - fx * up / z
                inside = (z > 0.1) & (u > 0.06 * cam.width) & (u < 0.94 * cam.width) & (v > 0.06 * cam.height) & (v < 0.94 * cam.height)
                if w.held is not None:
                    inside &= ~((u > 0.55 * cam.width) & (v > 0.6 * cam.height))
                seen = (inside & ~blocked).sum(axis=2)
                for pi, p in enumerate(pitches):
                    for idx in np.nonzero(seen[pi])[0]:
                        r, c = int(cells[idx, 0]), int(cells[idx, 1])
                        out.append((r, c, k, float(p), int(seen[pi, idx]), iid))
        return [o for o in out if (o[0], o[1], o[2], o[5]) not in self.blacklist]

    def plan_to(self, iids: list[int], objectnav: bool = False) -> bool:
        """Queue the actions to the cheapest pose that sees one of ``iids``; False if none."""
        a = self.world.agent
        start = self.graph.state_of(a.x, a.y, a.heading)
        dist, parent = self.graph.bfs(start)
        best = None
        for r, c, k, p, seen, iid in self.candidates(iids, objectnav):
            d = dist[r, c, k]
            if d < 0:
                continue
            cost = d + abs(p - a.pitch) / PITCH_STEP - 0.15 * seen
            key = (round(cost, 6), r, c, k, p)
            if best is None or key < best[0]:
                best = (key, (r, c, k, p, iid))
        if best is None:
            return False
        r, c, k, p, iid = best[1]
        names = self.graph.actions_to(parent, start, (r, c, k))
        look = "LookDown" if p > a.pitch else "LookUp"
        names += [look] * int(round(abs(p - a.pitch) / PITCH_STEP))
        self.queue = [Action(n) for n in names]
        self.pose_goal = (r, c, k, p, iid)
        return True

    def _blacklist_current(self, iid: int) -> None:
        """Give up the current cell and heading for ``iid`` (every pitch)."""
        a = self.world.agent
        r, c, k = self.graph.state_of(a.x, a.y, a.heading)
        self.blacklist.add((r, c, k, iid))

    # -- the policy --------------------------------------------------------------------

    def _interactable(self, iid: int) -> bool:
        w = self.world
        return iid == w.held or (w.is_visible(iid) and w.distance_to(iid) <= w.reach_m)

    def _already_done(self, action: str, tid: int) -> bool:
        """Whether an interaction subgoal's effect already holds (so the expert can take over
        an episode that another policy started, e.g. for relabelling)."""
        w = self.world
        if action == "pickup":
            return w.held == tid
        if action == "put":
            return w.held is None and self._put_done(tid)
        if action in ("open", "close"):
            return w.is_open.get(tid) == (action == "open")
        if action in ("toggle_on", "toggle_off"):
            return w.is_on.get(tid) == (action == "toggle_on")
        if action == "slice":
            return tid in w.sliced
        return False

    def _put_done(self, receptacle: int) -> bool:
        target = self.subgoals[self.index][1]
        return any(self.world.receptacle_of(o) == receptacle and self.world.inst(o).category == target
                   for o in self.world.objects)

    def _objectnav_done(self, category: str) -> bool:
        """Whether a stop here would succeed (so the expert's next decision is its stop)."""
        return objectnav_reached(self.world, category)

    def _emit(self) -> Action:
        self._last = self.queue.pop(0)
        return self._last

    def next_action(self) -> Action | None:
        """The next action, or None when every subgoal is done (or the expert gave up:
        :attr:`failed` then says why)."""
        w = self.world
        while self.index < len(self.subgoals) and not self.failed:
            if self.queue:
                return self._emit()
            action, target, _ = self.subgoals[self.index]
            tid = self.subgoal_ids[self.index]
            if action == "navigate":
                if self.task_type == "objectnav":
                    iids = sorted(i.iid for i in w.layout.instances.values() if i.category == target)
                    if self._objectnav_done(target):
                        self.index += 1
                        continue
                    if self.navigated:
                        self._blacklist_current(self.pose_goal[4] if self.pose_goal else tid)
                    if self.replans >= MAX_REPLANS or not self.plan_to(iids, objectnav=True):
                        self.failed = f"cannot reach a visible {target}"
                        break
                    self.replans += 1
                    self.navigated = True
                    continue
                if self.navigated or tid == w.held:  # arrived, or the target is already in hand
                    self.index += 1
                    self.navigated = False
                    continue
                if not self.plan_to([tid]):
                    self.failed = f"no pose sees the {target}"
                    break
                self.navigated = True
                continue
            self.navigated = False
            if self._already_done(action, tid):
                self.index += 1
                continue
            if not self._interactable(tid):
                if self.pose_goal is not None and self.pose_goal[4] == tid:
                    self._blacklist_current(tid)
                if self.replans >= MAX_REPLANS or not self.plan_to([tid]):
                    self.failed = f"cannot see the {target} to {action} it"
                    break
                self.replans += 1
                continue
            self.index += 1
            self.replans = 0
            self._last = Action(SUBGOAL_INTERACTIONS[action], object_id=tid)
            return self._last
        return None
