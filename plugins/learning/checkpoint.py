"""Moved to :mod:`step_plugins.step_model.checkpoint` in 0.2.0; this alias goes in 0.3.0 (CHANGELOG.md)."""

import warnings

from step_framework.errors import StageApiDeprecationWarning
from step_plugins.step_model.checkpoint import *  # noqa: F403

warnings.warn("step_plugins.learning.checkpoint moved to step_plugins.step_model.checkpoint (CHANGELOG.md, 0.2.0)",
              StageApiDeprecationWarning, stacklevel=2)
