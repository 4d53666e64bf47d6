"""Shared fixtures: one small valid_unseen split (all 8 task types) and its environment.

The environment is session-scoped: a fresh SAPIEN render context costs seconds, and every test
here can share one (each test resets the episode it needs).
"""

from __future__ import annotations

import pytest

from step_plugins.sapien_env.environment import SapienEnvironment
from step_plugins.sapien_env.params import SapienEnvParams


@pytest.fixture(scope="session")
def small_params() -> SapienEnvParams:
    return SapienEnvParams(split="valid_unseen", episodes=8, episodes_dir=None)


@pytest.fixture(scope="session")
def env(small_params: SapienEnvParams) -> SapienEnvironment:
    environment = SapienEnvironment(small_params)
    yield environment
    environment.close()


@pytest.fixture(scope="session")
def episodes(env: SapienEnvironment):
    return env.episodes()
