"""Moved to :mod:`step_plugins.step_model.model` in 0.2.0; this alias goes in 0.3.0 (CHANGELOG.md)."""

import warnings

from step_framework.errors import StageApiDeprecationWarning
from step_plugins.step_model.model import *  # noqa: F403

warnings.warn("step_plugins.learning.model moved to step_plugins.step_model.model (CHANGELOG.md, 0.2.0)",
              StageApiDeprecationWarning, stacklevel=2)
