"""pyproject.toml lists every plugin package and wires every plugin module to an entry point."""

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
    listed = set(PROJECT["tool"]["setuptools"]["packages"])
    assert folders <= listed, f"add {sorted(folders - listed)} to [tool.setuptools] packages"
    assert {p for p in listed if p.startswith("step_plugins.")} <= folders


def test_every_framework_package_is_listed():
    core = ROOT / "step_framework"
    folders = {".".join(("step_framework", *p.parent.relative_to(core).parts)) for p in core.rglob("__init__.py")}
    listed = set(PROJECT["tool"]["setuptools"]["packages"])
    assert folders == {p for p in listed if p.split(".")[0] == "step_framework"}, "update [tool.setuptools] packages"


def test_every_plugin_module_has_an_entry_point():
    modules = {f"step_plugins.{p.parent.name}.plugin" for p in (ROOT / "plugins").glob("*/plugin.py")}
    wired = set(PROJECT["project"]["entry-points"]["step_framework"].values())
    assert modules == wired
