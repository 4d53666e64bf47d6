"""The gymnasium wrapper."""

from __future__ import annotations

import numpy as np
from gymnasium.utils.env_checker import check_env

from step_plugins.sapien_env.gym_env import ACTIONS, SapienGymEnv


def test_gym_wrapper_passes_the_env_checker(episodes, small_params):
    gym_env = SapienGymEnv(small_params, render_mode="rgb_array")
    gym_env._episodes = episodes[:3]
    check_env(gym_env, skip_render_check=False)
    obs, info = gym_env.reset(seed=1, options={"episode_index": 0})
    assert gym_env.observation_space.contains(obs) and info["instruction"]
    obs, reward, terminated, truncated, info = gym_env.step(ACTIONS.index("MoveAhead"))
    assert isinstance(reward, float) and not terminated
    obs, reward, terminated, truncated, info = gym_env.step(ACTIONS.index("Stop"))
    assert terminated
    assert isinstance(gym_env.render(), np.ndarray)
    gym_env.close()


def test_gym_make_builds_the_registered_env():
    import gymnasium

    import step_plugins.sapien_env.gym_env as gym_env

    env = gymnasium.make(gym_env.GYM_ID, params={"split": "custom", "episodes": 1, "seed_start": 11,
                                                 "task_types": ["objectnav"], "episodes_dir": None})
    obs, info = env.reset(seed=0)
    assert obs["rgb"].shape == (240, 320, 3) and info["instruction"]
    env.close()
