"""Moved to :mod:`step_plugins.step_model.tiny` in 0.2.0; this alias goes in 0.3.0 (CHANGELOG.md)."""

import warnings

from step_framework.errors import StageApiDeprecationWarning
from step_plugins.step_model.tiny import *  # noqa: F403

warnings.warn("step_plugins.learning.tiny moved to step_plugins.step_model.tiny (CHANGELOG.md, 0.2.0)",
              StageApiDeprecationWarning, stacklevel=2)
