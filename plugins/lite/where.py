"""Where to look: the grid STEP-lite's where-to-look head predicts over, its target, its quality.

The model map (:data:`~step_plugins.lite.features.MAP_SIDE` pixels, heading up, the agent at
the centre; 12 m across with the default renderer) is cut into :data:`GRID` x :data:`GRID`
cells, the resolution of the map encoder's features (0.75 m each by default). For each of the
subgoal's two categories (:func:`~step_plugins.lite.features.subgoal_categories`) the head
gives a distribution over the cells: where the instances of that category are likely to be.

It is supervised (FILM's semantic search policy) with the true instance positions the data
engine stores as ``meta.where``: each instance weighs the same, an instance outside the window
counts at the window's edge in its direction, and the target is blurred by :data:`SIGMA`
cells. The planner never reads those positions; it reads its own prediction.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .features import MAP_SIDE

GRID: int = 16  # cells per side (the map encoder's feature resolution: MAP_SIDE / 4)
CELL: float = MAP_SIDE / GRID  # model-map pixels per cell
SIGMA: float = 0.75  # blur of the target, in cells
TOP_K: tuple[int, ...] = (1, 5, 10)


def clip_to_window(points: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
    """Model-map pixels [N, 2], each one outside the map square moved along the ray from
    ``centre`` to the square's edge (it keeps its direction)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(centre, dtype=np.float64)
    d = points - c
    lo, hi = 0.0, MAP_SIDE - 1e-3
    out = points.copy()
    for i, (dx, dy) in enumerate(d):
        t = 1.0
        for delta, origin in ((dx, c[0]), (dy, c[1])):
            if origin + t * delta > hi:
                t = (hi - origin) / delta
            if origin + t * delta < lo:
                t = (lo - origin) / delta
        out[i] = c + t * d[i]
    return out


def cell_index(points: np.ndarray) -> np.ndarray:
    """Flat cell index (row-major: y then x) of model-map pixels [N, 2] inside the square."""
    xy = np.clip(np.floor(np.asarray(points, dtype=np.float64).reshape(-1, 2) / CELL), 0, GRID - 1).astype(np.int64)
    return xy[:, 1] * GRID + xy[:, 0]


def target_distribution(points: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
    """The where-to-look target [GRID * GRID] of instances at model-map pixels [N, 2] (zeros
    when N is 0): each instance's cell, blurred by :data:`SIGMA` cells, instances equally weighted."""
    out = np.zeros(GRID * GRID, dtype=np.float64)
    if len(points) == 0:
        return out.astype(np.float32)
    axis = np.arange(GRID, dtype=np.float64)
    for cell in cell_index(clip_to_window(points, centre)):
        cy, cx = divmod(int(cell), GRID)
        blob = np.exp(-((axis[None, :] - cx) ** 2 + (axis[:, None] - cy) ** 2) / (2 * SIGMA**2))
        out += (blob / blob.sum()).ravel()
    return (out / len(points)).astype(np.float32)


def true_cells(points: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
    """Boolean [GRID * GRID]: the cells holding an instance (after clipping to the window)."""
    out = np.zeros(GRID * GRID, dtype=bool)
    if len(points):
        out[cell_index(clip_to_window(points, centre))] = True
    return out


def top_k_hit(probs: np.ndarray, cells: np.ndarray, k: int) -> float:
    """The chance that one of the true ``cells`` is among the ``k`` likeliest of ``probs`` (one
    row), cells of equal probability taken in random order (so a flat guess scores k / cells)."""
    best = probs[cells].max()
    above = int((probs > best).sum())
    if above >= k:
        return 0.0
    tied = probs == best
    t, m, r = int(tied.sum()), int((tied & cells).sum()), k - above
    if r >= t - m + 1:
        return 1.0
    miss = 1.0
    for i in range(r):  # C(t - m, r) / C(t, r)
        miss *= (t - m - i) / (t - i)
    return 1.0 - miss


def quality(probs: np.ndarray, cells: np.ndarray, k: Sequence[int] = TOP_K) -> dict[str, float]:
    """How well distributions [N, GRID * GRID] find the true cells [N, GRID * GRID] (rows without
    a true cell are left out): the mean probability mass on the true cells, the top-k recall (an
    instance's cell among the k likeliest, :func:`top_k_hit`) and the mean negative log of that mass."""
    keep = cells.any(axis=1)
    probs, cells = np.asarray(probs, dtype=np.float64)[keep], cells[keep]
    if len(probs) == 0:
        return {"n": 0}
    mass = (probs * cells).sum(axis=1)
    out = {"n": int(len(probs)), "mass": float(mass.mean()), "nll": float(-np.log(np.maximum(mass, 1e-12)).mean())}
    for top in k:
        out[f"top{top}"] = float(np.mean([top_k_hit(p, c, top) for p, c in zip(probs, cells)]))
    return out


class FrequencyPrior:
    """The baseline a learned head must beat: where a category's instances usually are on train
    layouts, as counts over (category, cell) (heading up, the agent at the centre), optionally
    sharpened by the map's labels: a cell that shows a label of category r is weighed by how much
    more often the category was found in cells showing r than elsewhere (its usual places, as
    counted on train layouts)."""

    def __init__(self, n_categories: int, alpha: float = 1.0) -> None:
        self.alpha = alpha
        self.cell = np.zeros((n_categories, GRID * GRID))
        self.with_label = np.zeros((n_categories, n_categories))  # found in a cell showing label r
        self.label_cells = np.zeros((n_categories, n_categories))  # cells showing label r (with c asked)
        self.found = np.zeros(n_categories)
        self.cells = np.zeros(n_categories)

    @staticmethod
    def _label_grid(label_cats: np.ndarray, label_uv: np.ndarray, n: int) -> np.ndarray:
        grid = np.zeros((GRID * GRID, n), dtype=bool)
        keep = label_cats >= 0
        if keep.any():
            grid[cell_index(label_uv[keep]), label_cats[keep]] = True
        return grid

    def add(self, category: int, target: np.ndarray, cells: np.ndarray, label_cats: np.ndarray,
            label_uv: np.ndarray) -> None:
        """Count one train sample: its category, target distribution, true cells and map labels."""
        n = self.cell.shape[0]
        self.cell[category] += target
        grid = self._label_grid(label_cats, label_uv, n)
        self.with_label[category] += grid[cells].sum(axis=0)
        self.label_cells[category] += grid.sum(axis=0)
        self.found[category] += cells.sum()
        self.cells[category] += GRID * GRID

    def predict(self, category: int, label_cats: np.ndarray | None = None,
                label_uv: np.ndarray | None = None) -> np.ndarray:
        """The prior distribution [GRID * GRID] for ``category`` (with the labels' lift when given)."""
        base = self.cell[category] + self.alpha / (GRID * GRID)
        log_p = np.log(base / base.sum())
        if label_cats is not None and label_uv is not None:
            grid = self._label_grid(label_cats, label_uv, self.cell.shape[0])
            rate = (self.with_label[category] + 0.5) / (self.label_cells[category] + 1.0)
            overall = (self.found[category] + 0.5) / (self.cells[category] + 1.0)
            log_p = log_p + grid.astype(np.float64) @ np.log(rate / overall)
        p = np.exp(log_p - log_p.max())
        return p / p.sum()
