"""step-sweep: the sweep file is validated like a recipe, expands into ordinary run folders, and
--resume skips finished cells (real simulator, two tiny cells)."""

from __future__ import annotations

import io
import json
import socket
import subprocess
import sys
import time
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
  - {{name: full, recipe: RECIPES/heuristic.yaml, overrides: [run.workers=1]}}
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


def test_two_sweeps_started_together_on_one_folder_one_runs_and_the_other_exits_2(tmp_path):
    toy = ROOT / "tests" / "toy" / "toy_plugin.py"
    (tmp_path / "toy.yaml").write_text(
        f'name: toy\nseed: 3\nplugins: ["{toy}"]\n'
        "environment: {type: toy_grid, params: {episodes: 6, reset_delay_s: 0.5}}\nplanner: {type: toy_greedy}\n")
    path = tmp_path / "sweep.yaml"
    path.write_text(f"name: s\nout_dir: {tmp_path / 'out'}\ncells:\n  - {{name: toy, recipe: toy.yaml}}\n")
    command = [str(Path(sys.executable).parent / "step-sweep"), str(path), "-q"]
    first = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    second = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    done = [(p, *p.communicate(timeout=120)) for p in (first, second)]
    assert sorted(p.returncode for p, _, _ in done) == [0, 2], [err for _, _, err in done]
    (winner, _, _), (_, _, refused) = sorted(done, key=lambda d: d[0].returncode)
    assert f"step-sweep pid {winner.pid} on host {socket.gethostname()}" in refused, refused
    lines = (tmp_path / "out" / "toy" / "results.jsonl").read_text().splitlines()
    assert sorted(json.loads(line)["episode_id"] for line in lines) == [f"grid-{i:03d}" for i in range(6)]
