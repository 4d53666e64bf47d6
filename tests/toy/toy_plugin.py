"""Test-only stages: a small grid world and planners, loaded by path from test recipes.

The grid is ``size`` × ``size`` cells of 0.25 m with walls on the border; the agent starts at
a corner and must reach the episode's goal cell (ObjectNav-like, one goal condition).
"""

from __future__ import annotations

import os
import signal
import time

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from step_framework import hookimpl
from step_framework.disk import DiskFull
from step_framework.stages import BuildContext, StageBase
from step_framework.types import (
    Action,
    Decision,
    EpisodeSpec,
    FailureCode,
    GoalStatus,
    Observation,
    PlannerInput,
    PlannerReply,
    Pose2D,
    Subgoal,
)
from step_framework.vocabulary import Vocabulary

CELL = 0.25
HEADINGS = {0: (1, 0), 90: (0, 1), 180: (-1, 0), 270: (0, -1)}


class GridParams(BaseModel):
    """A square grid world."""

    model_config = ConfigDict(extra="forbid")
    episodes: int = Field(6, ge=1, description="episodes in the split")
    size: int = Field(6, ge=3, description="cells per side")
    crash_on: list[str] = Field(default_factory=list, description="episode ids whose reset raises")
    kill_at: int | None = Field(None, description="SIGKILL this process when resetting episode number N")
    interrupt_at: int | None = Field(None, description="SIGINT this process when resetting episode number N")
    interrupts: int = Field(1, ge=1, description="how many SIGINTs interrupt_at sends")
    die_once_on: str | None = Field(None, description="episode id whose first reset ends this process at once")
    die_marker: str | None = Field(None, description="file that remembers die_once_on happened (across processes)")
    reset_delay_s: float = Field(0.0, ge=0, description="seconds each reset sleeps (a slow simulator)")
    disk_full_on: str | None = Field(None, description="episode id whose reset finds the disk full")


class GridWorld(StageBase):
    """A grid world; the goal is to stand on the goal cell and say stop."""

    def __init__(self, params: GridParams, context: BuildContext) -> None:
        self.params = params
        self.seed = context.seed
        self.resets = 0

    def vocabulary(self) -> Vocabulary:
        return Vocabulary(("Floor", "Wall", "Goal"), structural={"Floor", "Wall"}, traversable={"Floor"})

    def public_info_keys(self) -> frozenset[str]:
        """Every stage may read the agent's cell and the goal's (the instruction names it)."""
        return frozenset({"cell", "goal"})

    def episodes(self) -> list[EpisodeSpec]:
        rng = np.random.default_rng(self.seed)
        out = []
        for i in range(self.params.episodes):
            gx, gy = (int(v) for v in rng.integers(1, self.params.size - 1, size=2))
            out.append(
                EpisodeSpec(
                    episode_id=f"grid-{i:03d}",
                    task_type="reach" if i % 2 == 0 else "reach_far",
                    instruction=f"go to the goal at cell {gx},{gy}",
                    subgoals=(Subgoal("navigate", "Goal"),),
                    expert_length=gx + gy - 2 + (1 if gy > 1 else 0),
                    seed=1000 + i,
                    info={"goal": [gx, gy]},
                )
            )
        return out

    def _observation(self, failure: FailureCode | None = None, message: str = "") -> Observation:
        x, y = self.cell
        rgb = np.zeros((4, 4, 3), np.uint8)
        return Observation(
            rgb=rgb,
            depth=np.ones((4, 4), np.float32),
            intrinsics=np.eye(3),
            camera_to_world=np.eye(4),
            pose=Pose2D(x * CELL, y * CELL, float(self.heading)),
            last_action_success=failure is None,
            last_action_failure=failure,
            last_action_message=message,
            step=self.steps,
            info={"cell": [x, y], "goal": list(self.goal)},
        )

    def reset(self, episode: EpisodeSpec) -> Observation:  # type: ignore[override]
        self.resets += 1
        time.sleep(self.params.reset_delay_s)
        if self.params.kill_at is not None and self.resets == self.params.kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
        if self.params.interrupt_at is not None and self.resets == self.params.interrupt_at:
            for _ in range(self.params.interrupts):
                os.kill(os.getpid(), signal.SIGINT)
        if episode.episode_id == self.params.die_once_on and self.params.die_marker:
            if not os.path.exists(self.params.die_marker):
                open(self.params.die_marker, "w").close()
                os._exit(1)
        if episode.episode_id == self.params.disk_full_on:
            raise DiskFull(f"{episode.episode_id}.bin", 4096, 0)
        if episode.episode_id in self.params.crash_on:
            raise RuntimeError(f"scene of {episode.episode_id} failed to load")
        self.cell = (1, 1)
        self.heading = 0
        self.steps = 0
        self.goal = tuple(episode.info["goal"])
        self.stopped = False
        return self._observation()

    def step(self, action: Action) -> Observation:
        self.steps += 1
        if action.name == "RotateLeft":
            self.heading = (self.heading + 90) % 360
        elif action.name == "RotateRight":
            self.heading = (self.heading - 90) % 360
        elif action.name == "MoveAhead":
            dx, dy = HEADINGS[self.heading]
            nx, ny = self.cell[0] + dx, self.cell[1] + dy
            if not (1 <= nx < self.params.size - 1 and 1 <= ny < self.params.size - 1):
                return self._observation(FailureCode.BLOCKED, "blocked by a wall")
            self.cell = (nx, ny)
        else:
            return self._observation(FailureCode.UNKNOWN_ACTION, f"{action.name} is not supported here")
        return self._observation()

    def close(self) -> None:
        marker = os.environ.get("STEP_TEST_CLOSE_DIR")
        if marker:
            open(os.path.join(marker, f"closed-{os.getpid()}"), "w").close()

    def goal_status(self, stopped: bool) -> GoalStatus:
        """Reaching the goal cell counts whatever ended the episode (``stopped`` is ignored)."""
        reached = self.cell == self.goal
        return GoalStatus(int(reached), 1, reached)


class GreedyParams(BaseModel):
    """A planner that walks to the goal cell, with optional random detours."""

    model_config = ConfigDict(extra="forbid")
    detour_probability: float = Field(0.0, ge=0, le=1, description="chance of a random turn each step")
    fail_build: bool = Field(False, description="raise while being built (tests start-up failures)")


class GreedyPlanner(StageBase):
    """Turns towards the goal and walks; randomness comes from the seeded global numpy RNG."""

    def __init__(self, params: GreedyParams, context: BuildContext) -> None:
        if params.fail_build:
            raise RuntimeError("planner weights are corrupt")
        self.params = params

    def decide(self, planner_input: PlannerInput) -> PlannerReply:
        obs = planner_input.observation
        x, y = obs.info["cell"]
        gx, gy = obs.info["goal"]
        if (x, y) == (gx, gy):
            return PlannerReply(Decision(kind="stop"), reasoning="on the goal cell")
        if np.random.random() < self.params.detour_probability:
            return PlannerReply(Decision(kind="base_action", action="RotateLeft"), reasoning="random detour", tokens_in=3)
        want = 0 if gx > x else 180 if gx < x else 90 if gy > y else 270
        if int(obs.pose.heading_deg) % 360 == want:
            return PlannerReply(Decision(kind="base_action", action="MoveAhead"), reasoning="facing the goal",
                                tokens_in=5, tokens_out=1)
        return PlannerReply(Decision(kind="base_action", action="RotateLeft"), reasoning="turning to the goal",
                            tokens_in=5, tokens_out=1, latency_ms=1.0)


@hookimpl
def step_register_stages(registry) -> None:
    registry.add("environment", "toy_grid", lambda p, c: GridWorld(p, c), params=GridParams, summary="test grid world")
    registry.add("planner", "toy_greedy", lambda p, c: GreedyPlanner(p, c), params=GreedyParams, summary="test planner")
