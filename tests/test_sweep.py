"""step-sweep: the sweep file is validated like a recipe, expands into ordinary run folders, and
--resume skips finished cells (real simulator, two tiny cells)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from step_framework import sweep_cli
from step_framework.sweep import SWEEP_FILE, is_complete, load_sweep

ROOT = Path(__file__).resolve().parent.parent
SMALL = [
    "environment.params.split=custom", "environment.params.seed_start=4242", "environment.params.episodes=1",
    "environment.params.rooms_max=2", "environment.params.task_types=[objectnav]", "run.max_steps=200",
]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(text.replace("RECIPES", str(ROOT / "recipes")))
    return path


def _main(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    return sweep_cli.main(list(argv), out=out, err=err), out.getvalue(), err.getvalue()


def test_cells_grid_splits_and_seeds_expand_into_named_run_folders(tmp_path):
    path = _write(tmp_path, f"""
name: s
out_dir: {tmp_path / 'out'}
splits: [valid_seen, valid_unseen]
seeds: [0, 1]
overrides: [run.episodes=2]
grid: {{planner.params.max_search_turns: [4, 8]}}
cells:
  - {{name: full, recipe: RECIPES/full.yaml, overrides: [run.workers=1]}}
""")
    _, runs = load_sweep(path)
    assert len(runs) == 8
    first = runs[0]
    assert first.run_dir == tmp_path / "out" / "full-max_search_turns=4-valid_seen-s0"
    assert first.overrides == ("run.episodes=2", "run.workers=1", "planner.params.max_search_turns=4",
                               "environment.params.split=valid_seen", "seed=0", f"run.out_dir={first.run_dir}")
    assert len({r.run_dir for r in runs}) == 8


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ("name: s\ncells: []\n", "cells"),
        ("name: s\ncells: [{name: a, recipe: RECIPES/full.yaml, overide: []}]\n", "cells.0.overide: unknown field"),
        ("name: s\ncells: [{name: a, recipe: nowhere.yaml}]\n", "recipe file not found"),
        ("name: s\ncells: [{name: a, recipe: RECIPES/full.yaml}, {name: a, recipe: RECIPES/full.yaml}]\n", "share a name"),
        ("name: s\ncells: [{name: a, recipe: RECIPES/full.yaml, overrides: [planner.type=nope]}]\n", "unknown planner 'nope'"),
    ],
)
def test_mistakes_exit_2_naming_the_key(tmp_path, body, words):
    code, _, err = _main(str(_write(tmp_path, body)), "--dry-run")
    assert code == 2 and words in err, err
    assert "Traceback" not in err


def test_a_sweep_runs_its_cells_and_resume_skips_finished_ones(tmp_path):
    cache = tmp_path / "episodes"
    overrides = ", ".join(f'"{o}"' for o in [*SMALL, f"environment.params.episodes_dir={cache}", "run.workers=1"])
    path = _write(tmp_path, f"""
name: s
out_dir: {tmp_path / 'out'}
overrides: [{overrides}]
cells:
  - {{name: expert, recipe: RECIPES/expert.yaml}}
  - {{name: full, recipe: RECIPES/full.yaml}}
""")
    code, out, err = _main(str(path), "-q")
    assert code == 0, err
    for cell in ("expert", "full"):
        assert is_complete(tmp_path / "out" / cell), cell
    plan = json.loads((tmp_path / "out" / SWEEP_FILE).read_text())
    assert [r["run_dir"] for r in plan["runs"]] == ["expert", "full"]
    assert "[cell 2/2] full: SR" in out
    code, _, err = _main(str(path), "-q")
    assert code == 2 and "--resume" in err
    code, out, _ = _main(str(path), "-q", "--resume")
    assert code == 0 and out.count("complete, skipped") == 2
