"""Which category channels of the semantic map hold a cell, found once per map revision.

The planner asks at every decision whether each category it might walk to shows on the map.
A map that gives a ``revision`` (``SemanticMap.revision``) keeps its answers until the grid
changes; between two decisions the grid is often the same (turns, tilts and failed actions that
showed nothing new), so the channels are not scanned again. A map without one is scanned every
time.
"""

from __future__ import annotations

import cv2
import numpy as np

from step_framework.types import SemanticMap


class MappedChannels:
    """Per category channel: whether the map shows it on any cell (kept per grid and revision)."""

    def __init__(self) -> None:
        self._grid: np.ndarray | None = None
        self._revision: int | None = None
        self._known: dict[int, bool] = {}

    def holds(self, semantic_map: SemanticMap, channel: int) -> bool:
        """Whether category channel ``channel`` (0 = the first category) has a cell set."""
        if semantic_map.revision is None:
            return self._scan(semantic_map, channel)
        if semantic_map.grid is not self._grid or semantic_map.revision != self._revision:
            self._grid, self._revision, self._known = semantic_map.grid, semantic_map.revision, {}
        found = self._known.get(channel)
        if found is None:
            found = self._known[channel] = self._scan(semantic_map, channel)
        return found

    @staticmethod
    def _scan(semantic_map: SemanticMap, channel: int) -> bool:
        return cv2.hasNonZero(semantic_map.grid[2 + channel].view(np.uint8))
