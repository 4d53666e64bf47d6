"""A plugin that registers a stage of a kind the framework does not have."""

from step_framework import hookimpl


@hookimpl
def step_register_stages(registry):
    registry.add("detector", "yolo", lambda p, c: None)
