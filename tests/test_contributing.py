"""The stage in CONTRIBUTING.md works as printed: its code blocks become a package that runs."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from step_framework.runner import run_file

ROOT = Path(__file__).resolve().parents[1]
TOY = Path(__file__).parent / "toy" / "toy_plugin.py"


def _blocks() -> dict[str, str]:
    text = (ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8")
    found = {}
    for block in re.findall(r"```python\n(.*?)```", text, flags=re.S):
        first = block.splitlines()[0]
        assert first.startswith("# "), "each python block in CONTRIBUTING.md starts with its file name"
        found[first[2:].strip()] = block
    return found


def test_contributing_example_registers_and_runs(tmp_path, monkeypatch):
    for name, code in _blocks().items():
        if not name.startswith("my_planner/"):
            continue
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        (path.parent / "__init__.py").touch()
        path.write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    recipe = tmp_path / "turn.yaml"
    recipe.write_text(
        f"name: turn\nplugins: ['{TOY}', my_planner.plugin]\n"
        "environment: {type: toy_grid, params: {episodes: 2}}\n"
        "planner: {type: turn, params: {turns: 2}}\n"
        f"run: {{out_dir: '{tmp_path / 'runs'}'}}\n"
    )
    try:
        outcome = run_file(recipe, show_progress=False)
    finally:
        for module in [m for m in sys.modules if m.startswith("my_planner")]:
            del sys.modules[module]
    assert [r.planner_calls for r in outcome.results] == [3, 3]
    assert [r.steps for r in outcome.results] == [2, 2]


def test_contributing_vocabulary_example_builds(tmp_path, monkeypatch):
    blocks = _blocks()
    path = tmp_path / "my_world" / "vocabulary.py"
    path.parent.mkdir()
    path.write_text(blocks["my_world/vocabulary.py"])
    monkeypatch.syspath_prepend(str(tmp_path))
    from my_world.vocabulary import workshop

    try:
        vocabulary = workshop()
    finally:
        for module in [m for m in sys.modules if m.startswith("my_world")]:
            del sys.modules[module]
    assert vocabulary.station("heat") == "Kiln" and vocabulary.expand("heat", "Crate")[2].target == "Crate"
