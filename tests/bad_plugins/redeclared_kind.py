"""A plugin that declares a kind another plugin (tests/toy/kind_plugin.py) already declares."""

from step_framework import hookimpl


@hookimpl
def step_register_kinds(kinds):
    kinds.add("scorer", ("rate",), summary="rates episodes")
