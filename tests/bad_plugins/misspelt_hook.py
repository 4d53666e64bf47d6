"""A plugin with a typo in its hook name (step_register_stage instead of step_register_stages)."""

from step_framework import hookimpl


@hookimpl
def step_register_stage(registry):
    registry.add("planner", "never", lambda p, c: None)
