import numpy as np

from step_framework.types import Pose2D, SemanticMap
from step_plugins.lite.mapped import MappedChannels


def _map(revision):
    grid = np.zeros((2 + 3, 20, 20), dtype=np.uint8)
    return SemanticMap(grid, ("Apple", "Mug", "Fridge"), 0.05, (0.0, 0.0), Pose2D(0.0, 0.0, 0.0), revision=revision)


def test_channels_are_scanned_again_only_for_a_new_revision_or_grid():
    m = _map(0)
    mapped = MappedChannels()
    assert not mapped.holds(m, 1)
    m.grid[3, 4, 4] = 1
    assert not mapped.holds(m, 1)  # revision unchanged: the mapper says nothing changed
    m.revision = 1
    assert mapped.holds(m, 1) and not mapped.holds(m, 0)
    other = _map(1)  # another grid with the same revision number
    assert not mapped.holds(other, 1)


def test_a_map_without_a_revision_is_scanned_every_time():
    m = _map(None)
    mapped = MappedChannels()
    assert not mapped.holds(m, 2)
    m.grid[4, 0, 0] = 1
    assert mapped.holds(m, 2)
