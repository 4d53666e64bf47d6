"""A plugin that registers a planner under a name the toy plugin already uses."""

from step_framework import hookimpl


@hookimpl
def step_register_stages(registry):
    registry.add("planner", "toy_greedy", lambda p, c: None)
