"""Shared synthetic scenes for the perception tests (an analytic ray-cast world, no simulator)."""

from __future__ import annotations

import pytest

from step_plugins.perception import synthetic


@pytest.fixture
def kitchen() -> synthetic.Scene:
    return synthetic.kitchen()


@pytest.fixture
def categories() -> tuple[str, ...]:
    return synthetic.KITCHEN_CATEGORIES
