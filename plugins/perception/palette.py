"""Colours of the Annotated Semantic Map (RGB): fixed map classes plus one hue per category."""

from __future__ import annotations

import colorsys

import numpy as np

UNEXPLORED = (255, 255, 255)
FREE = (232, 232, 226)
OBSTACLE = (110, 110, 110)
TRAJECTORY = (40, 110, 230)
AGENT = (220, 30, 30)
TEXT = (0, 0, 0)


def category_colours(count: int) -> np.ndarray:
    """``count`` distinct RGB colours (golden-ratio hues, alternating saturation and value)."""
    out = np.zeros((count, 3), dtype=np.uint8)
    for i in range(count):
        hue = (0.07 + i * 0.618033988749895) % 1.0
        sat = (0.85, 0.6, 0.95)[i % 3]
        val = (0.88, 0.72, 0.6)[(i // 3) % 3]
        r, g, b = colorsys.hsv_to_rgb(hue, sat, val)
        out[i] = (int(r * 255), int(g * 255), int(b * 255))
    return out
