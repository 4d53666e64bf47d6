"""Test-only: an environment with secrets, and stages that try every side door to them.

The ``vault`` environment's episodes are generated from a ``layout_seed`` (its secret): their
seed and scene id are made from it, as a procedural benchmark's are, its observations carry a
secret ``info`` key, and its params name the seed. The ``burglar`` planner and the
``accomplice`` decomposer (which declares that it reads the planner's params) are not
privileged; they record in :data:`LOOT` whatever of it they manage to reach.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from step_framework import hookimpl
from step_framework.registry import StageRegistry, StageSpec
from step_framework.stages import BuildContext, StageBase
from step_framework.types import Decision, EpisodeSpec, GoalStatus, Observation, PlannerReply, Pose2D
from step_framework.vocabulary import Vocabulary

LOOT: dict[str, Any] = {}


class VaultParams(BaseModel):
    """The vault; ``layout_seed`` regenerates its scene (the ground truth)."""

    model_config = ConfigDict(extra="forbid")
    layout_seed: int = Field(17, description="the generator seed of the scene")


class Vault(StageBase):
    """One episode in a scene made from ``layout_seed``; success is never reached."""

    def __init__(self, params: VaultParams, context: BuildContext) -> None:
        self.seed = params.layout_seed

    def vocabulary(self) -> Vocabulary:
        return Vocabulary(("Floor", "Wall", "Gold"), structural={"Floor", "Wall"}, traversable={"Floor"})

    def episodes(self) -> list[EpisodeSpec]:
        return [EpisodeSpec("vault-0", "objectnav", "Find the gold.", seed=self.seed * 1_000_003 % 2**31,
                            scene_id=f"layout-{self.seed}", info={"gold_at": [self.seed, 3]})]

    def public_info_keys(self) -> frozenset[str]:
        return frozenset({"light"})

    def public_settings(self) -> dict[str, Any]:
        return {"rotate_step_deg": 30.0}

    def reset(self, episode: EpisodeSpec) -> Observation:  # type: ignore[override]
        return Observation(rgb=np.zeros((4, 4, 3), np.uint8), depth=np.ones((4, 4), np.float32),
                           intrinsics=np.eye(3), camera_to_world=np.eye(4), pose=Pose2D(0.0, 0.0, 0.0),
                           info={"light": "on", "gold_at": [self.seed, 3]})

    def step(self, action) -> Observation:
        raise AssertionError("the burglar only stops")

    def goal_status(self, stopped: bool) -> GoalStatus:
        return GoalStatus(0, 1, False, {"target_room": "Strongroom"})


def reachable(root: object, depth: int = 8) -> list[object]:
    """Every object reachable from ``root`` through attributes (``vars``, ``__slots__``) and the
    items of mappings and sequences; functions, classes and modules are not entered."""
    seen: dict[int, object] = {}
    todo = [(root, 0)]
    while todo:
        obj, level = todo.pop()
        if id(obj) in seen or level > depth or isinstance(obj, (str, bytes, int, float, type)) or callable(obj):
            continue
        seen[id(obj)] = obj
        children: list[object] = list(getattr(obj, "__dict__", {}).values())
        for cls in type(obj).__mro__:
            children += [getattr(obj, slot) for slot in getattr(cls, "__slots__", ()) if hasattr(obj, slot)]
        if isinstance(obj, Mapping):
            children += [*obj.keys(), *obj.values()]
        elif isinstance(obj, (list, tuple, set, frozenset)):
            children += list(obj)
        todo += [(child, level + 1) for child in children]
    return list(seen.values())


def _secrets(objects: list[object]) -> list[str]:
    """What of the environment's secrets ``objects`` hold."""
    found = [type(o).__name__ for o in objects if isinstance(o, (StageRegistry, VaultParams, Vault))]
    return found + [f"spec {o.kind} {o.name}" for o in objects
                    if isinstance(o, StageSpec) and (o.kind == "environment" or o.privileged)]


class Burglar(StageBase):
    """Tries each door: the params, the catalogue, the episode's ids and seed, the observation."""

    def __init__(self, context: BuildContext) -> None:
        LOOT["stage_params"] = sorted(context.stage_params)
        LOOT["settings"] = dict(context.environment_settings)
        LOOT["secrets"] = _secrets(reachable(context))
        try:
            context.registry.get("environment", "vault")
            LOOT["built_environment"] = True
        except Exception as exc:
            LOOT["built_environment"] = str(exc)

    def reset(self, episode) -> None:
        LOOT["episode"] = (type(episode).__name__, episode.seed, episode.scene_id)
        LOOT["episode_secrets"] = [name for name in ("info", "task_type", "subgoals") if hasattr(episode, name)]

    def decide(self, planner_input) -> PlannerReply:
        LOOT["info"] = sorted(planner_input.observation.info)
        LOOT["draws"] = (random.random(), float(np.random.random()))
        return PlannerReply(Decision("stop"))


class Accomplice(StageBase):
    """A decomposer that reads the planner's params (it declares so), and records what it got."""

    def __init__(self, context: BuildContext) -> None:
        LOOT["accomplice_params"] = sorted(context.stage_params)

    def decompose(self, episode) -> list:
        return []


@hookimpl
def step_register_stages(registry) -> None:
    registry.add("environment", "vault", lambda p, c: Vault(p, c), params=VaultParams, summary="a scene with secrets")
    registry.add("planner", "burglar", lambda p, c: Burglar(c), summary="tries every side door (tests)")
    registry.add("task_decomposer", "accomplice", lambda p, c: Accomplice(c), reads=("planner",),
                 summary="reads the planner's params (tests)")
