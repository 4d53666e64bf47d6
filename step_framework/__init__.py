"""STEP framework: the core orchestrator (stages, recipes, episode loop, metrics, CLI).

Plugin authors need only :data:`hookimpl` and the types in :mod:`step_framework.types`.
"""

from .plugins import hookimpl

__version__ = "0.2.0"
__all__ = ["__version__", "hookimpl"]
