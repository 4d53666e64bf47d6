"""A ``gymnasium.Env`` over the sapien environment, for RL users (as with ManiSkill or Habitat).

Observations are a dict (``rgb``, ``depth``, ``instance_ids``, ``pose`` = x, y, heading in
degrees, ``pitch``, ``held`` = category index + 1 or 0). Actions are discrete: the five
navigation actions, the seven interactions and Stop (:data:`ACTIONS`). An interaction targets
the interactable instance that covers most of a central window of the view (``target_window``,
a fraction of the image side), like a crosshair. The reward is the change in the fraction of
goal conditions met; an episode terminates on Stop or when the goal is reached (ObjectNav's
goal is met only by a Stop within 1 m of a visible target, so it terminates on Stop), and is
truncated after ``max_steps`` actions or ``max_failed_actions`` failures (ALFRED: 1000, 10).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from step_framework.types import Action, BaseAction, EpisodeSpec, GoalStatus, Interaction, Observation

from .environment import SapienEnvironment
from .params import PITCH_RANGE, SapienEnvParams
from .vocabulary import CATEGORIES

ACTIONS: tuple[str, ...] = tuple(a.value for a in BaseAction) + tuple(a.value for a in Interaction) + ("Stop",)


class SapienGymEnv(gym.Env):
    """Gymnasium wrapper; one episode of the configured split per ``reset``."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        params: SapienEnvParams | dict[str, Any] | None = None,
        render_mode: str | None = None,
        max_steps: int = 1000,
        max_failed_actions: int = 10,
        target_window: float = 0.2,
    ) -> None:
        if not isinstance(params, SapienEnvParams):
            params = SapienEnvParams.model_validate(params or {})
        self.env = SapienEnvironment(params)
        self.render_mode = render_mode
        self.max_steps = max_steps
        self.max_failed_actions = max_failed_actions
        self.target_window = target_window
        h, w = params.height, params.width
        self.observation_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (h, w, 3), dtype=np.uint8),
                "depth": spaces.Box(0.0, np.inf, (h, w), dtype=np.float32),
                "instance_ids": spaces.Box(0, 2**16, (h, w), dtype=np.int32),
                "pose": spaces.Box(-np.inf, np.inf, (3,), dtype=np.float32),
                "pitch": spaces.Box(PITCH_RANGE[0], PITCH_RANGE[1], (1,), dtype=np.float32),
                "held": spaces.Discrete(len(CATEGORIES) + 1),
            }
        )
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._episodes: list[EpisodeSpec] | None = None
        self._last: Observation | None = None
        self._steps = 0
        self._failed = 0
        self._progress = 0.0
        window = np.zeros((h, w), dtype=bool)
        dh, dw = max(1, int(h * target_window / 2)), max(1, int(w * target_window / 2))
        window[h // 2 - dh: h // 2 + dh, w // 2 - dw: w // 2 + dw] = True
        self._window = window

    @property
    def episodes(self) -> list[EpisodeSpec]:
        if self._episodes is None:
            self._episodes = self.env.episodes()
        return self._episodes

    def _obs(self, o: Observation) -> dict[str, Any]:
        held = CATEGORIES.index(o.held_object) + 1 if o.held_object else 0
        return {
            "rgb": o.rgb.copy(),
            "depth": o.depth.copy(),
            "instance_ids": o.instance_ids.astype(np.int32),
            "pose": np.array([o.pose.x, o.pose.y, o.pose.heading_deg], dtype=np.float32),
            "pitch": np.array([o.camera_pitch_deg], dtype=np.float32),
            "held": held,
        }

    def _info(self, o: Observation, status: GoalStatus) -> dict[str, Any]:
        return {
            "episode_id": self.env.episode.episode_id if self.env.episode else "",
            "instruction": self.env.episode.instruction if self.env.episode else "",
            "success": status.success,
            "goal_conditions": (status.conditions_met, status.conditions_total),
            "last_action_success": o.last_action_success,
            "message": o.last_action_message,
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "episode_index" in options:
            index = int(options["episode_index"])
        else:
            index = int(self.np_random.integers(len(self.episodes)))
        self._last = self.env.reset(self.episodes[index])
        self._steps = self._failed = 0
        status = self.env.goal_status(stopped=False)
        self._progress = status.fraction
        return self._obs(self._last), self._info(self._last, status)

    def step(self, action: int):
        if self._last is None:
            raise RuntimeError("call reset() before step()")
        name = ACTIONS[int(action)]
        mask = self._window if name in {a.value for a in Interaction} else None
        self._last = self.env.step(Action(name, mask=mask))
        self._steps += 1
        self._failed += int(not self._last.last_action_success)
        status = self.env.goal_status(stopped=name == "Stop")
        reward = status.fraction - self._progress
        self._progress = status.fraction
        terminated = name == "Stop" or status.success
        truncated = not terminated and (self._steps >= self.max_steps or self._failed >= self.max_failed_actions)
        return self._obs(self._last), float(reward), terminated, truncated, self._info(self._last, status)

    def render(self):
        if self.render_mode == "rgb_array" and self._last is not None:
            return self._last.rgb
        return None

    def close(self) -> None:
        self.env.close()


GYM_ID = "step/SapienHousehold-v0"
if GYM_ID not in gym.registry:
    gym.register(id=GYM_ID, entry_point="step_plugins.sapien_env.gym_env:SapienGymEnv", max_episode_steps=1000)
