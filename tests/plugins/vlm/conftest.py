"""Tiny random checkpoints (Qwen2.5-VL, GroundingDINO, SAM), built once per test session."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from step_framework.types import EpisodeSpec, Marker, Observation, PlannerInput, Pose2D, Subgoal


@dataclass(frozen=True)
class TinyModels:
    qwen_vl: Path
    grounding_dino: Path
    sam: Path


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory: pytest.TempPathFactory) -> TinyModels:
    from step_plugins.vlm import tiny

    root = tmp_path_factory.mktemp("tiny_models")
    return TinyModels(
        qwen_vl=tiny.build_tiny_qwen_vl(root / "qwen_vl"),
        grounding_dino=tiny.build_tiny_grounding_dino(root / "grounding_dino"),
        sam=tiny.build_tiny_sam(root / "sam"),
    )


def _observation(height: int = 120, width: int = 160, seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    return Observation(
        rgb=rng.integers(0, 256, (height, width, 3), dtype=np.uint8),
        depth=np.full((height, width), 2.0, dtype=np.float32),
        intrinsics=np.array([[80.0, 0, width / 2], [0, 80.0, height / 2], [0, 0, 1]]),
        camera_to_world=np.eye(4),
        pose=Pose2D(0.0, 0.0, 0.0),
    )


def _planner_input(markers: bool = True, **overrides) -> PlannerInput:
    episode = EpisodeSpec(
        "ep-0", "pick_and_place_simple", "Put an apple in the fridge.",
        subgoals=(Subgoal("navigate", "Apple"), Subgoal("pickup", "Apple")), seed=3,
    )
    observation = _observation()
    prompted = observation.rgb.copy()
    prompted[:10] = 255
    fields = dict(
        instruction=episode.instruction,
        observation=observation,
        episode=episode,
        subgoal=episode.subgoals[0],
        subgoals=episode.subgoals,
        prompted_view=prompted if markers else None,
        markers={i: Marker(i, (10.0 * i, 100.0), (0.25 * i, 0.0, 0.0)) for i in range(3)} if markers else {},
    )
    fields.update(overrides)
    return PlannerInput(**fields)


@pytest.fixture
def make_observation():
    """``make_observation(height=120, width=160, seed=0)``: a random-colour observation."""
    return _observation


@pytest.fixture
def make_planner_input():
    """``make_planner_input(markers=True, **fields)``: a planner input for a two-subgoal episode."""
    return _planner_input


class VocabularyOnly:
    """Just enough environment for factories that read the environment's vocabulary (sapien's)."""

    def vocabulary(self):
        from step_plugins.sapien_env.vocabulary import VOCABULARY

        return VOCABULARY


@pytest.fixture
def environment_stub() -> VocabularyOnly:
    """An environment that only has ``vocabulary()`` (the sapien vocabulary)."""
    return VocabularyOnly()
