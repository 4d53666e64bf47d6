"""A real third-party plugin package is pip-installed and found through its entry point."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parent / "plugin_package"
TOY = Path(__file__).parent / "toy" / "toy_plugin.py"


def _pip(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "pip", "-q", *args], check=True, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def installed_example_plugin():
    _pip("install", "--no-deps", "--no-build-isolation", str(PACKAGE))
    try:
        yield
    finally:
        _pip("uninstall", "-y", "step-example-plugin")


def test_entry_point_plugin_is_discovered_and_its_stage_runs(installed_example_plugin, run_step, tmp_path):
    listing = run_step(["plugins"], cwd=tmp_path)
    assert listing.returncode == 0, listing.stderr
    assert "example (step-example-plugin 1.2.3) step_example_plugin" in listing.stdout
    assert "planner wall_follower" in listing.stdout

    recipe = tmp_path / "walk.yaml"
    recipe.write_text(
        f"name: walk\nplugins: ['{TOY}']\n"
        "environment: {type: toy_grid, params: {episodes: 2}}\n"
        "planner: {type: wall_follower, params: {moves: 12}}\n"
        f"run: {{out_dir: '{tmp_path / 'runs'}'}}\n"
    )
    ran = run_step([str(recipe), "-q"], cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    lines = (tmp_path / "runs" / "results.jsonl").read_text().splitlines()
    assert len(lines) == 2
    provenance = (tmp_path / "runs" / "provenance.json").read_text()
    assert '"step-example-plugin": "1.2.3"' in provenance
