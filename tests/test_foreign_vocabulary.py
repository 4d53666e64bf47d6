"""The default stages in a world they were not written for: a third-party environment's vocabulary.

``tests/toy/box_world.py`` has categories none of the default plugins name (Crate, Bench,
Stand, Kiln) and its own phrases ("box" for Crate). The rules decomposer, the gt segmenter,
the marker prompter, the voxel mapper, the map renderer, the FMM planner and the heuristic
planner read everything they need from its ``vocabulary()``.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from step_framework.runner import build_stages, prepare, close_stages, run_file

BOX_WORLD = Path(__file__).parent / "toy" / "box_world.py"
STAGES = {
    "segmenter": {"type": "gt"},
    "marker_prompter": {"type": "som"},
    "mapper": {"type": "voxel", "params": {"shape": [160, 160]}},
    "map_renderer": {"type": "asm"},
    "task_decomposer": {"type": "rules"},
    "local_planner": {"type": "fmm"},
    "planner": {"type": "heuristic"},
}


def _recipe(tmp_path: Path) -> Path:
    recipe = {"name": "box", "seed": 0, "plugins": [str(BOX_WORLD)], "environment": {"type": "box_world"}, **STAGES,
              "run": {"episodes": 2, "max_steps": 300, "out_dir": str(tmp_path / "run")}}
    path = tmp_path / "box.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return path


def test_stages_take_their_facts_from_the_environment(tmp_path):
    plugins, loaded = prepare(_recipe(tmp_path))
    stages = build_stages(loaded.recipe, plugins)
    try:
        episode = stages.environment.episodes()[0]
        subgoals = [(s.action, s.target, s.receptacle) for s in stages.task_decomposer.decompose(episode)]
        assert subgoals == [("navigate", "Crate", None), ("pickup", "Crate", None), ("navigate", "Bench", None),
                            ("put", "Crate", "Bench")]
        observation = stages.environment.reset(episode)
        segmentation = stages.segmenter.segment(observation)
        assert set(segmentation.categories) == {"Floor", "Wall", "Crate", "Bench", "Stand", "Kiln"}
        semantic_map = stages.mapper.update(observation, segmentation)
        assert semantic_map.categories == ("Crate", "Bench", "Stand", "Kiln")  # structure gets no channel
    finally:
        close_stages(stages)


def test_the_default_method_solves_the_foreign_task(tmp_path):
    outcome = run_file(_recipe(tmp_path), show_progress=False)
    results = [json.loads(line) for line in (outcome.run_dir / "results.jsonl").read_text().splitlines()]
    assert [r["error"] for r in results] == [None, None]
    assert outcome.metrics["sr"] > 0, [(r["stop_reason"], r["steps"]) for r in results]
