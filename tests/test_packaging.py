"""pyproject.toml lists every plugin package (and the core's sub-packages) and wires every plugin module to an entry point."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_plugin_folder_is_a_listed_package():
    plugins = ROOT / "plugins"
    folders = {
        ".".join(("step_plugins", *p.parent.relative_to(plugins).parts))
        for p in plugins.rglob("__init__.py")
        if p.parent != plugins
    }
    core = {f"step_framework.{p.parent.name}" for p in (ROOT / "step_framework").glob("*/__init__.py")}
    listed = set(PROJECT["tool"]["setuptools"]["packages"])
    assert folders | core <= listed, f"add {sorted((folders | core) - listed)} to [tool.setuptools] packages"
    assert listed - {"step_framework", "step_plugins"} <= folders | core


def test_every_plugin_module_has_an_entry_point():
    modules = {f"step_plugins.{p.parent.name}.plugin" for p in (ROOT / "plugins").glob("*/plugin.py")}
    wired = set(PROJECT["project"]["entry-points"]["step_framework"].values())
    assert modules == wired


def test_the_core_commands_are_console_scripts():
    from importlib import import_module

    scripts = PROJECT["project"]["scripts"]
    assert scripts["step-report"] == "step_framework.report.cli:main"
    for target in (scripts["step-run"], scripts["step-report"]):
        module, _, attr = target.partition(":")
        assert callable(getattr(import_module(module), attr))
