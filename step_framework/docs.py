"""Generates docs/hooks.md from the hook specs: ``python -m step_framework.docs > docs/hooks.md``."""

from __future__ import annotations

import inspect

from . import hookspecs


def hooks_markdown() -> str:
    """The hook reference as Markdown, one section per hook, in source order."""
    lines = [
        "# Hook reference",
        "",
        "Generated from `step_framework/hookspecs.py` by `python -m step_framework.docs`; "
        "a test fails when it is stale.",
        "",
    ]
    specs = [
        (name, obj)
        for name, obj in vars(hookspecs).items()
        if name.startswith("step_") and inspect.isfunction(obj)
    ]
    for name, function in specs:
        signature = str(inspect.signature(function)).replace("'", "")
        lines += [f"## `{name}{signature}`", "", inspect.getdoc(function) or "", ""]
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    print(hooks_markdown(), end="")
