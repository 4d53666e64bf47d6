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

from step_framework.types import GridStamp, SemanticMap


class MappedChannels:
    """Per category channel: whether the map shows it on any cell (kept per grid and revision)."""

    def __init__(self) -> None:
        self._stamp: GridStamp | None = None
        self._known: dict[int, bool] = {}

    def holds(self, semantic_map: SemanticMap, channel: int) -> bool:
        """Whether category channel ``channel`` (0 = the first category) has a cell set."""
        if self._stamp is None or not self._stamp.matches(semantic_map):
            self._stamp, self._known = semantic_map.stamp(), {}
        found = self._known.get(channel)
        if found is None:
            found = cv2.hasNonZero(semantic_map.grid[2 + channel].view(np.uint8))
            if self._stamp is not None:  # a map without a revision is scanned every time
                self._known[channel] = found
        return found
