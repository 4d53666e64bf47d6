"""Importing what a string names: a module (dotted name or ``.py`` file) or a ``"module:attribute"``.

The one home of both lookups: plugin loading, the stage registry's lazy factories and the
trainer use them. Both raise ``ImportError`` or ``AttributeError``; callers turn those into a
:class:`~step_framework.errors.UserError` that names what asked for the import.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from types import ModuleType
from typing import Any


def import_module_or_file(name: str) -> ModuleType:
    """The module ``name`` names: a dotted module name, or a path ending in ``.py`` (imported once
    per process, as a module named after its path)."""
    if not name.endswith(".py"):
        return importlib.import_module(name)
    module_name = "step_local_plugin_" + "".join(c if c.isalnum() else "_" for c in name)
    if module_name in sys.modules:
        return sys.modules[module_name]
    spec = importlib.util.spec_from_file_location(module_name, name)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {name}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    return module


def import_attribute(spec: str) -> Any:
    """The attribute ``spec`` names as ``"module:attribute"``, importing the module."""
    module_name, colon, attribute = spec.partition(":")
    if not (colon and module_name and attribute):
        raise ImportError(f"'{spec}' is not of the form 'module:attribute'")
    return getattr(importlib.import_module(module_name), attribute)
