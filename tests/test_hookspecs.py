"""Meta-tests (datasette-style): every hook is documented, in docs/hooks.md, and tested."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from step_framework import hookspecs
from step_framework.docs import hooks_markdown

ROOT = Path(__file__).resolve().parents[1]
HOOKS = sorted(name for name, obj in vars(hookspecs).items() if name.startswith("step_") and callable(obj))


def test_hook_names_are_prefixed():
    assert HOOKS and all(name.startswith("step_") for name in HOOKS)


@pytest.mark.parametrize("name", HOOKS)
def test_hook_has_docstring_with_every_param(name):
    function = getattr(hookspecs, name)
    doc = inspect.getdoc(function) or ""
    assert doc.splitlines() and doc.splitlines()[0].endswith("."), f"{name}: summary line missing"
    for param in inspect.signature(function).parameters:
        assert f":param {param}:" in doc, f"{name}: parameter {param} undocumented"


@pytest.mark.parametrize("name", HOOKS)
def test_hook_has_a_test(name):
    tests = "".join(p.read_text() for p in (ROOT / "tests").rglob("test_*.py") if p.name != "test_hookspecs.py")
    assert re.search(rf"\b{name}\b", tests), f"no test mentions {name}"


def test_docs_hooks_md_is_generated_from_the_specs():
    expected = hooks_markdown()
    actual = (ROOT / "docs" / "hooks.md").read_text(encoding="utf-8")
    assert actual == expected, "docs/hooks.md is stale: run `python -m step_framework.docs > docs/hooks.md`"
