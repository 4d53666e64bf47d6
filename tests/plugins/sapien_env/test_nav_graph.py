"""The expert's navigation graph and sight lines: the fast forms give the plain forms' answers."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from step_plugins.sapien_env.expert import _DIRS, MOVES, NavGraph, boxes_meet, rays_blocked
from step_plugins.sapien_env.layout import generate


def plain_search(graph: NavGraph, start: tuple[int, int, int]) -> tuple[np.ndarray, dict]:
    """Breadth-first over (row, col, heading) tuples, first in first out, moves tried in order."""
    rows, cols = graph.free.shape
    dist = np.full((rows, cols, graph.k), -1, dtype=np.int32)
    parent: dict = {}
    dist[start] = 0
    queue = deque([start])
    while queue:
        r, c, k = queue.popleft()
        moves = [((r, c, (k + 1) % graph.k), MOVES[0]), ((r, c, (k - 1) % graph.k), MOVES[1])]
        step = _DIRS.get(int(round(k * graph.step)) % 360)
        if step is not None:
            nr, nc = r + step[0], c + step[1]
            if 0 <= nr < rows and 0 <= nc < cols and graph.free[nr, nc]:
                moves.append(((nr, nc, k), MOVES[2]))
        for state, name in moves:
            if dist[state] < 0:
                dist[state] = dist[r, c, k] + 1
                parent[state] = ((r, c, k), name)
                queue.append(state)
    return dist, parent


def walk_back(parent: dict, start: tuple, goal: tuple) -> list[str]:
    names, state = [], goal
    while state != start:
        state, name = parent[state]
        names.append(name)
    return names[::-1]


@pytest.mark.parametrize("seed, rooms, rotate_step", [(0, 1, 90.0), (3, 4, 90.0), (5, 2, 45.0), (11, 3, 90.0)])
def test_distances_and_every_path_are_those_of_a_plain_search(seed, rooms, rotate_step):
    graph = NavGraph(generate(seed, rooms), rotate_step)
    free = np.argwhere(graph.free)
    for start in (tuple(int(v) for v in free[len(free) // 3]) + (1,), tuple(int(v) for v in free[-1]) + (0,)):
        dist, paths = graph.bfs(start)
        expected, parent = plain_search(graph, start)
        assert (dist == expected).all()
        assert (dist >= 0).sum() > 10 * graph.k  # the search left the start cell
        for goal in parent:
            assert graph.actions_to(paths, start, goal) == walk_back(parent, start, goal)


def test_a_blocked_lattice_point_is_never_entered():
    graph = NavGraph(generate(2, 2), 90.0)
    start = tuple(int(v) for v in np.argwhere(graph.free)[0]) + (0,)
    dist, _ = graph.bfs(start)
    assert (dist[~graph.free] == -1).all()


def test_a_box_away_from_the_rays_cuts_none_of_them_and_the_filter_keeps_every_one_that_does():
    rng = np.random.default_rng(0)
    origins = rng.uniform(0.0, 2.0, (40, 3))
    targets = rng.uniform(0.0, 2.0, (40, 3))
    lo = rng.uniform(-3.0, 5.0, (300, 3))
    hi = lo + rng.uniform(0.05, 1.0, (300, 3))
    cuts = rays_blocked(origins, targets, lo, hi)
    points = np.concatenate([origins, targets])
    near = boxes_meet(lo, hi, points.min(axis=0), points.max(axis=0))
    assert cuts.any() and not near.all()
    assert not cuts[:, ~near].any()  # every box the filter drops cuts no ray
    assert (rays_blocked(origins, targets, lo[near], hi[near]).any(axis=1) == cuts.any(axis=1)).all()
