"""Finding and loading plugins: the ``step_framework`` entry-point group plus named modules."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib.metadata import entry_points

import pluggy

from . import hookspecs
from .errors import UserError
from .importing import import_module_or_file
from .kinds import KindRegistry
from .registry import StageRegistry

ENTRY_POINT_GROUP = "step_framework"
#: Set to any non-empty value to skip entry-point discovery (only named modules load).
DISABLE_AUTOLOAD_ENV = "STEP_DISABLE_PLUGIN_AUTOLOAD"
#: The core's own plugins: they implement hooks the same way any plugin does.
INTERNAL_PLUGINS: tuple[str, ...] = ("step_framework.metrics",)

hookimpl = pluggy.HookimplMarker(ENTRY_POINT_GROUP)


@dataclass(frozen=True)
class PluginInfo:
    """Where a loaded plugin came from."""

    name: str
    module: str
    distribution: str = ""
    version: str = ""


@dataclass
class Plugins:
    """The loaded plugin manager and the stages its plugins registered."""

    manager: pluggy.PluginManager
    stages: StageRegistry
    infos: list[PluginInfo] = field(default_factory=list)

    @property
    def hook(self) -> pluggy.HookRelay:
        return self.manager.hook


def _new_manager() -> pluggy.PluginManager:
    manager = pluggy.PluginManager(ENTRY_POINT_GROUP)
    manager.add_hookspecs(hookspecs)
    return manager


def import_plugin(module_name: str, origin: str) -> object:
    """Import a plugin by dotted name, or by file path when it ends in ``.py``; a failure is a
    :class:`UserError` that names the plugin and ``origin`` (who asked for it)."""
    try:
        return import_module_or_file(module_name)
    except Exception as exc:  # a broken plugin must name itself, whatever it raised
        raise UserError(
            f"plugin '{module_name}' ({origin}) failed to import: {type(exc).__name__}: {exc}",
            hint="fix or reinstall that package, or set "
            f"{DISABLE_AUTOLOAD_ENV}=1 to skip installed plugins",
        ) from exc


def load_plugins(modules: Sequence[str] = (), autoload: bool | None = None) -> Plugins:
    """Load the internal plugins, installed entry points and ``modules``; register stages.

    :param modules: extra plugin modules by dotted name (a recipe's ``plugins:``).
    :param autoload: discover the entry-point group (default: unless the env var is set).
    """
    if autoload is None:
        autoload = not os.environ.get(DISABLE_AUTOLOAD_ENV)
    manager = _new_manager()
    infos: list[PluginInfo] = []

    def register(obj: object, info: PluginInfo) -> None:
        if manager.is_registered(obj) or manager.has_plugin(info.name):
            return
        try:
            manager.register(obj, name=info.name)
        except pluggy.PluginValidationError as exc:
            raise UserError(
                f"plugin {info.name} ({info.module}) does not match the hook specs: {exc}",
                hint="hook functions are named step_* after the specs in "
                "step_framework/hookspecs.py and take a subset of their arguments",
            ) from exc
        infos.append(info)

    for module_name in INTERNAL_PLUGINS:
        register(import_plugin(module_name, "internal"), PluginInfo(module_name, module_name, "step-framework"))
    if autoload:
        for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
            dist = ep.dist
            obj = import_plugin(ep.value, f"entry point '{ep.name}'")
            register(
                obj,
                PluginInfo(
                    ep.name,
                    ep.value,
                    dist.metadata["Name"] if dist else "",
                    dist.version if dist else "",
                ),
            )
    for module_name in modules:
        register(import_plugin(module_name, "named by the recipe or -p"), PluginInfo(module_name, module_name))

    try:
        manager.check_pending()
    except pluggy.PluginValidationError as exc:
        raise UserError(
            f"unknown hook in plugin {exc.plugin!r}: {exc}",
            hint="check the spelling against step_framework/hookspecs.py (every hook starts with step_)",
        ) from exc

    kinds = KindRegistry()
    _fill(kinds, manager.hook.step_register_kinds, "kinds")  # every kind before any stage
    stages = StageRegistry(kinds)
    _fill(stages, manager.hook.step_register_stages, "registry")
    return Plugins(manager, stages, infos)


def _fill(registry: KindRegistry | StageRegistry, hook: pluggy.HookCaller, argument: str) -> None:
    """Call each plugin's ``hook`` with ``registry``, crediting what it adds to that plugin."""
    for impl in reversed(hook.get_hookimpls()):
        registry.current_plugin = impl.plugin_name
        impl.function(**{argument: registry})
    registry.current_plugin = "?"
