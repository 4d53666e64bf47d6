"""End to end on the real simulator: every default stage, through the recipe runner.

A small custom split (apartments of one or two rooms, three episodes: ObjectNav, pick-and-place, and a
heating task) is run twice — with the full default pipeline of recipes/full.yaml (the shipped
STEP-lite weights) and with the environment's privileged expert — and both must produce complete metrics; the expert must
solve every episode. No simulator mocks: SAPIEN renders on the CPU.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from step_framework.runner import run_file

ROOT = Path(__file__).resolve().parent.parent
FULL = ROOT / "recipes" / "full.yaml"
SMALL_SPLIT = [
    "environment.params.split=custom",
    "environment.params.seed_start=4249",  # instructions in train wording: the honest rules parser reads them
    "environment.params.episodes=3",
    "environment.params.rooms_max=2",
    "environment.params.task_types=[objectnav, pick_and_place_simple, pick_heat_then_place_in_recep]",
    "run.episodes=3",
    "run.max_steps=400",
]
METRICS = ("sr", "gc", "plw_sr", "plw_gc", "spl", "planner_calls_mean", "steps_mean")


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("episodes")


def _run(tmp: Path, cache: Path, *overrides: str) -> tuple[dict, list[dict]]:
    out = tmp / "run"
    run_file(FULL, [*SMALL_SPLIT, f"environment.params.episodes_dir={cache}", f"run.out_dir={out}", *overrides],
             show_progress=False)
    metrics = json.loads((out / "metrics.json").read_text())
    results = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    return metrics, results


def test_full_default_pipeline_runs_and_reports_metrics(tmp_path, cache_dir):
    metrics, results = _run(tmp_path, cache_dir)
    assert len(results) == 3 and metrics["errors"] == 0, [r["error"] for r in results if r["error"]]
    for key in METRICS:
        assert key in metrics, key
    assert {r["task_type"] for r in results} == {"objectnav", "pick_and_place_simple", "pick_heat_then_place_in_recep"}
    assert set(metrics["by_task_type"]) == {r["task_type"] for r in results}
    for r in results:
        assert r["steps"] > 0 and r["planner_calls"] > 0 and r["expert_length"]
    # point-level planning: on the whole several low-level actions per planner call
    assert sum(r["planner_calls"] for r in results) < sum(r["steps"] for r in results)
    objectnav = next(r for r in results if r["task_type"] == "objectnav")
    assert objectnav["success"], objectnav


def test_expert_solves_the_same_episodes(tmp_path, cache_dir):
    metrics, results = _run(
        tmp_path, cache_dir, "planner.type=expert", "planner.params={}", "segmenter=null", "marker_prompter=null",
        "mapper=null", "map_renderer=null", "task_decomposer=null", "local_planner=null",
    )
    assert metrics["errors"] == 0
    assert metrics["sr"] == 1.0 and metrics["gc"] == 1.0
    assert all(r["steps"] == r["expert_length"] for r in results)


@pytest.mark.parametrize("name", ["heuristic", "oracle-goal", "no-map", "rgb-only", "noisy-seg"])
def test_the_heuristic_recipes_validate(name):
    from step_framework.runner import prepare

    _, loaded = prepare(ROOT / "recipes" / f"{name}.yaml")
    recipe = loaded.recipe
    assert recipe.name == name and recipe.planner.type == "heuristic"
    assert recipe.environment.params.get("split") == "valid_unseen"
    if name == "oracle-goal":
        assert recipe.task_decomposer.type == "oracle"
    if name == "rgb-only":
        assert recipe.marker_prompter is None and recipe.map_renderer is None


def test_the_full_recipe_runs_the_shipped_learned_planner_and_its_old_name_is_the_same_recipe():
    from step_framework.runner import prepare

    full = prepare(FULL)[1].recipe
    assert full.planner.type == "step_lite" and full.planner.params.get("weights") is None  # the shipped file
    assert full.environment.params.get("split") == "valid_unseen" and full.oracle == ["segmentation"]
    heuristic = prepare(ROOT / "recipes" / "heuristic.yaml")[1].recipe
    assert heuristic.model_dump(exclude={"name", "description", "planner"}) == full.model_dump(
        exclude={"name", "description", "planner"})
    old = prepare(ROOT / "recipes" / "full-learned.yaml")[1].recipe
    assert old.model_dump(exclude={"name"}) == full.model_dump(exclude={"name"})
