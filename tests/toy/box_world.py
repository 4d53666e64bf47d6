"""A third-party environment with a vocabulary of its own: a ray-cast room of boxes.

Its categories (``Crate``, ``Bench``, ``Stand``, ``Kiln``) are none of the SAPIEN benchmark's.
It follows ALFRED's action rules: 0.25 m moves, 90° turns, 15° tilts; an interaction needs
its target visible and within 1.5 m; Put needs a held object and a receptacle. One task: put
the crate (which starts on the stand) on the bench.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from step_framework import hookimpl
from step_framework.stages import BuildContext, StageBase
from step_framework.types import (
    Action,
    EpisodeSpec,
    FailureCode,
    GoalStatus,
    Observation,
    Pose2D,
    Subgoal,
)
from step_framework.vocabulary import OBJECT, Vocabulary
from step_plugins.perception import synthetic

REACH_M = 1.5
VOCABULARY = Vocabulary(
    categories=("Floor", "Wall", "Crate", "Bench", "Stand", "Kiln"),
    structural=frozenset({"Floor", "Wall"}),
    traversable=frozenset({"Floor"}),
    pickupable=frozenset({"Crate"}),
    receptacles=frozenset({"Bench", "Stand", "Kiln"}),
    openable=frozenset({"Kiln"}),
    large=frozenset({"Floor", "Wall", "Bench", "Stand", "Kiln"}),
    usual_places={"Crate": ("Stand", "Bench")},
    expansions={"heat": (Subgoal("navigate", "Kiln"), Subgoal("open", "Kiln"), Subgoal("put", OBJECT, "Kiln"),
                         Subgoal("close", "Kiln"))},
    phrases={"box": "Crate", "workbench": "Bench", "packing case": "Crate"},
    plurals={"packing case": "packing cases"},
    held_out=frozenset({"packing case"}),  # wording only its evaluation may use (test_privilege.py)
)


class BoxWorldParams(BaseModel):
    """The box room."""

    model_config = ConfigDict(extra="forbid")
    episodes: int = Field(2, ge=1, le=4, description="episodes (start poses) in the split")


class BoxWorld(StageBase):
    """A 5 m room: a stand with a crate on it, a bench, a kiln; put the crate on the bench."""

    STARTS = ((-1.5, -1.5, 90.0), (1.5, -1.5, 180.0), (-1.5, 1.0, 0.0), (0.0, -1.5, 90.0))

    def __init__(self, params: BoxWorldParams, context: BuildContext) -> None:
        self.params = params

    def vocabulary(self) -> Vocabulary:
        return VOCABULARY

    def episodes(self) -> list[EpisodeSpec]:
        return [
            EpisodeSpec(f"box-{i}", "pick_and_place_simple", "Put the box on the workbench.", seed=i,
                        info={"start": self.STARTS[i]})
            for i in range(self.params.episodes)
        ]

    def reset(self, episode: EpisodeSpec) -> Observation:
        self.scene = synthetic.room(5.0)
        self.bench = self.scene.add((1.2, 1.2, 0.0), (2.2, 2.0, 0.8), "Bench")
        self.stand = self.scene.add((-2.2, 1.4, 0.0), (-1.6, 2.0, 0.6), "Stand")
        self.scene.add((1.6, -2.2, 0.0), (2.2, -1.5, 1.0), "Kiln")
        self.crate = self.scene.add((-2.0, 1.6, 0.6), (-1.8, 1.8, 0.8), "Crate")
        x, y, heading = episode.info["start"]
        self.pose = Pose2D(x, y, heading)
        self.pitch = 30.0
        self.held: synthetic.Box | None = None
        self.steps = 0
        return self._observe()

    def _observe(self, failure: FailureCode | None = None, message: str = "") -> Observation:
        obs = synthetic.render(self.scene, self.pose, pitch_down_deg=self.pitch)
        self._last = obs
        held = self.held.category if self.held else None
        return replace(
            obs,
            instance_categories={i: c for i, c in obs.instance_categories.items() if i in set(np.unique(obs.instance_ids))},
            held_object=held, held_object_id=self.held.instance_id if self.held else None,
            last_action_success=failure is None, last_action_failure=failure, last_action_message=message,
            step=self.steps,
        )

    def _box(self, instance_id: int) -> synthetic.Box | None:
        return next((b for b in self.scene.boxes if b.instance_id == instance_id), None)

    def _blocked(self, x: float, y: float) -> bool:
        return any(b.lo[0] - 0.2 < x < b.hi[0] + 0.2 and b.lo[1] - 0.2 < y < b.hi[1] + 0.2 for b in self.scene.boxes)

    def _target(self, action: Action) -> tuple[synthetic.Box | None, FailureCode | None]:
        ids = self._last.instance_ids
        pixels = ids[action.mask] if action.mask is not None else np.array([action.object_id or 0])
        pixels = pixels[pixels > synthetic.FLOOR_ID]
        if not pixels.size:
            return None, FailureCode.NO_TARGET
        box = self._box(int(np.bincount(pixels).argmax()))
        if box is None or box.category in VOCABULARY.structural:
            return None, FailureCode.NOT_INTERACTABLE
        near = np.clip([self.pose.x, self.pose.y, 1.5], box.lo, box.hi)
        if math.dist(near, (self.pose.x, self.pose.y, 1.5)) > REACH_M:
            return None, FailureCode.OUT_OF_REACH
        return box, None

    def step(self, action: Action) -> Observation:
        self.steps += 1
        name = action.name
        if name == "MoveAhead":
            h = math.radians(self.pose.heading_deg)
            x, y = self.pose.x + 0.25 * math.cos(h), self.pose.y + 0.25 * math.sin(h)
            if self._blocked(x, y):
                return self._observe(FailureCode.BLOCKED, "bumped into something")
            self.pose = Pose2D(round(x, 6), round(y, 6), self.pose.heading_deg)
        elif name in ("RotateLeft", "RotateRight"):
            turn = 90.0 if name == "RotateLeft" else -90.0
            self.pose = Pose2D(self.pose.x, self.pose.y, (self.pose.heading_deg + turn) % 360.0)
        elif name in ("LookUp", "LookDown"):
            pitch = self.pitch + (15.0 if name == "LookDown" else -15.0)
            if not -30.0 <= pitch <= 60.0:
                return self._observe(FailureCode.PITCH_LIMIT, "cannot tilt further")
            self.pitch = pitch
        elif name == "PickupObject":
            box, failure = self._target(action)
            if failure is not None or box is None:
                return self._observe(failure, "cannot pick that up")
            if box.category not in VOCABULARY.pickupable or self.held is not None:
                return self._observe(FailureCode.NOT_INTERACTABLE, "cannot pick that up")
            self.scene.boxes.remove(box)
            self.held = box
        elif name == "PutObject":
            box, failure = self._target(action)
            if self.held is None:
                return self._observe(FailureCode.NOT_HELD, "holding nothing")
            if failure is not None or box is None:
                return self._observe(failure, "cannot put it there")
            if box.category not in VOCABULARY.receptacles:
                return self._observe(FailureCode.NOT_INTERACTABLE, "cannot put it there")
            cx, cy = (box.lo[0] + box.hi[0]) / 2, (box.lo[1] + box.hi[1]) / 2
            self.scene.boxes.append(synthetic.Box((cx - 0.1, cy - 0.1, box.hi[2]), (cx + 0.1, cy + 0.1, box.hi[2] + 0.2),
                                                  self.held.instance_id, self.held.category))
            self.held = None
        else:
            return self._observe(FailureCode.UNKNOWN_ACTION, f"{name} is not supported here")
        return self._observe()

    def goal_status(self, stopped: bool) -> GoalStatus:
        """The crate on the bench counts whatever ended the episode (``stopped`` is ignored)."""
        crate, bench = self._box(self.crate), self._box(self.bench)
        on_bench = crate is not None and bench is not None and crate.lo[2] == bench.hi[2] and (
            bench.lo[0] <= crate.lo[0] <= bench.hi[0] and bench.lo[1] <= crate.lo[1] <= bench.hi[1])
        return GoalStatus(int(on_bench), 1, on_bench)

    def close(self) -> None:
        """Nothing to release."""


@hookimpl
def step_register_stages(registry) -> None:
    registry.add("environment", "box_world", lambda p, c: BoxWorld(p, c), params=BoxWorldParams,
                 summary="a ray-cast room of boxes with its own vocabulary (tests)")
