"""A plugin whose planner lacks the protocol's decide() method."""

from step_framework import hookimpl


class Lazy:
    """Has no decide()."""


@hookimpl
def step_register_stages(registry):
    registry.add("planner", "lazy", lambda p, c: Lazy())
