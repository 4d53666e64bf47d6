"""The mapper on the ``sapien`` environment's own frames, against its ground-truth occupancy."""

import numpy as np
import pytest

from step_framework.plugins import load_plugins
from step_framework.stages import BuildContext
from step_framework.types import Action
from step_plugins.perception.gt import GtSegmenter
from step_plugins.perception.params import VoxelParams
from step_plugins.perception.voxel import VoxelMapper



@pytest.fixture(scope="module")
def env():
    stages = load_plugins().stages
    if "sapien" not in stages.names("environment"):
        pytest.skip("the sapien environment plugin is not installed")
    spec = stages.get("environment", "sapien")
    params = spec.params.model_validate(
        {"split": "custom", "episodes": 2, "rooms_min": 1, "rooms_max": 1, "task_types": ["objectnav"]}
    )
    env = spec.build(params, BuildContext(seed=0))
    yield env
    env.close()


def _dilate(mask: np.ndarray) -> np.ndarray:
    """Cells within one cell (8-neighbourhood) of a True cell."""
    padded = np.pad(mask, 1)
    out = np.zeros_like(mask)
    for dr in range(3):
        for dc in range(3):
            out |= padded[dr:dr + mask.shape[0], dc:dc + mask.shape[1]]
    return out


@pytest.mark.parametrize("index", [0, 1])
def test_full_turn_in_a_sapien_room_matches_the_ground_truth_map(env, index):
    episode = env.episodes()[index]
    vocabulary = env.vocabulary()
    segmenter = GtSegmenter(vocabulary.categories, vocabulary.traversable)
    mapper = VoxelMapper(VoxelParams(), vocabulary.categories, vocabulary.structural, vocabulary.traversable)
    obs = env.reset(episode)
    m = mapper.update(obs, segmenter.segment(obs))
    for _ in range(4):  # a full turn, 90° at a time
        obs = env.step(Action("RotateLeft"))
        m = mapper.update(obs, segmenter.segment(obs))
    truth = env.ground_truth_occupancy(m.resolution, m.origin, m.obstacle.shape)
    mapped = m.obstacle > 0
    explored = m.explored > 0
    # what a turn on the spot can observe: the cells it saw, and the cells next to the free
    # space it saw (the near face of a wall, not the wall's inside or the rooms behind it)
    observable = explored | _dilate(explored & ~mapped)
    visible_truth = truth & observable
    iou = (mapped & visible_truth).sum() / (mapped | visible_truth).sum()
    raw = (mapped & truth).sum() / (mapped | truth).sum()
    print(f"{episode.episode_id}: IoU {iou:.3f} over the observable cells, {raw:.3f} over the whole map")
    assert iou >= 0.8
    assert (mapped & ~truth).sum() <= 0.05 * mapped.sum()  # almost nothing mapped where nothing is
