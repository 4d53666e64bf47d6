"""The runner with test-only stages: run folder, resume after a kill, crashes, seeds, workers."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from step_framework.cli import main
from step_framework.errors import UserError
from step_framework.metrics import WALL_CLOCK_METRICS
from step_framework.runner import run_file
from step_framework.types import WALL_CLOCK_FIELDS

TESTS = Path(__file__).resolve().parent
TOY_PLUGIN = TESTS / "toy" / "toy_plugin.py"
BAD_PLUGINS = TESTS / "bad_plugins"


def _results(run_dir) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "results.jsonl").read_text().splitlines()]


def test_run_folder_holds_recipe_provenance_results_and_metrics(toy_recipe, tmp_path, capsys):
    path = toy_recipe()
    assert main([str(path), "-q"]) == 0
    out = capsys.readouterr().out
    assert "SR%" in out and "reach_far" in out
    run_dir = tmp_path / "runs" / "toy"
    recipe = yaml.safe_load((run_dir / "recipe.yaml").read_text())
    assert recipe["environment"]["params"]["size"] == 6 and recipe["environment"]["params"]["crash_on"] == []
    provenance = json.loads((run_dir / "provenance.json").read_text())
    assert provenance["packages"]["step-framework"]
    assert {"numpy", "pydantic", "pluggy"} <= set(provenance["packages"])
    assert "commit" in provenance["git"] and provenance["command"][0] == "step-run"
    assert len(_results(run_dir)) == 6
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key in ("episodes", "sr", "gc", "plw_sr", "plw_gc", "spl", "steps_mean", "planner_calls_mean",
                "planner_latency_ms_mean", "tokens_in_mean", "tokens_out_mean", "errors", "by_task_type"):
        assert key in metrics
    assert metrics["complete"] is True and metrics["sr"] == 1.0
    assert set(metrics["by_task_type"]) == {"reach", "reach_far"}
    assert (run_dir / "run.log").read_text().count("episode grid-") == 6


def test_the_frozen_recipe_reproduces_the_run(toy_recipe, tmp_path):
    first = run_file(toy_recipe(planner_params="{detour_probability: 0.3}"), show_progress=False)
    frozen = first.run_dir / "recipe.yaml"
    second = run_file(frozen, [f"run.out_dir={tmp_path / 'again'}"], show_progress=False)
    strip = lambda rs: [{k: v for k, v in r.to_dict().items() if k not in WALL_CLOCK_FIELDS} for r in rs]  # noqa: E731
    assert strip(first.results) == strip(second.results)


def test_same_seed_same_results_and_a_different_seed_differs(toy_recipe, tmp_path):
    path = toy_recipe(planner_params="{detour_probability: 0.4}", env_params="{episodes: 8}")
    runs = [
        run_file(path, [f"run.out_dir={tmp_path / name}", f"seed={seed}"], show_progress=False)
        for name, seed in (("a", 3), ("b", 3), ("c", 4))
    ]
    steps = [[r.steps for r in run.results] for run in runs]
    assert steps[0] == steps[1]
    assert steps[0] != steps[2]


def test_a_crashing_episode_is_recorded_and_the_others_complete(toy_recipe, tmp_path, capsys):
    path = toy_recipe(env_params="{crash_on: [grid-002]}")
    assert main([str(path), "-q"]) == 0
    results = {r["episode_id"]: r for r in _results(tmp_path / "runs" / "toy")}
    assert len(results) == 6
    assert "scene of grid-002 failed to load" in results["grid-002"]["error"]
    assert "Traceback" in results["grid-002"]["error"] and results["grid-002"]["success"] is False
    assert all(r["error"] is None and r["success"] for k, r in results.items() if k != "grid-002")
    metrics = json.loads((tmp_path / "runs" / "toy" / "metrics.json").read_text())
    assert metrics["errors"] == 1 and abs(metrics["sr"] - 5 / 6) < 1e-9


def test_fail_fast_stops_at_the_first_error(toy_recipe, tmp_path, capsys):
    path = toy_recipe(env_params="{crash_on: [grid-001]}")
    assert main([str(path), "-q", "--fail-fast"]) == 1
    assert "grid-001" in capsys.readouterr().err
    assert [r["episode_id"] for r in _results(tmp_path / "runs" / "toy")] == ["grid-000", "grid-001"]


def test_resume_after_a_kill_loses_and_repeats_nothing(toy_recipe, tmp_path, run_step):
    path = toy_recipe(env_params="{kill_at: 4}")
    killed = run_step([str(path), "-q"], cwd=tmp_path)
    assert killed.returncode == -signal.SIGKILL
    run_dir = tmp_path / "runs" / "toy"
    assert [r["episode_id"] for r in _results(run_dir)] == ["grid-000", "grid-001", "grid-002"]
    again = run_step([str(path), "-q"], cwd=tmp_path)
    assert again.returncode == 2 and "already holds a run" in again.stderr
    changed = run_step([str(path), "-q", "--resume", "environment.params.size=7"], cwd=tmp_path)
    assert changed.returncode == 2 and "differs" in changed.stderr
    # kill_at counts resets per process: the resumed process resets only the 3 missing episodes
    resumed = run_step([str(path), "-q", "--resume"], cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    ids = [r["episode_id"] for r in _results(run_dir)]
    assert ids == [f"grid-{i:03d}" for i in range(6)]
    assert json.loads((run_dir / "metrics.json").read_text())["complete"] is True


def test_ctrl_c_stops_cleanly_and_keeps_what_was_written(toy_recipe, tmp_path, run_step):
    path = toy_recipe(env_params="{interrupt_at: 3}")
    interrupted = run_step([str(path), "-q"], cwd=tmp_path)
    assert interrupted.returncode == 130
    assert "--resume" in interrupted.stderr and "Traceback" not in interrupted.stderr
    run_dir = tmp_path / "runs" / "toy"
    assert len(_results(run_dir)) == 3  # the running episode finishes, then the run stops
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["episodes"] == 3 and metrics["complete"] is False
    resumed = run_step([str(path), "-q", "--resume"], cwd=tmp_path)
    assert resumed.returncode == 0 and len(_results(run_dir)) == 6


def test_a_second_ctrl_c_stops_at_once(toy_recipe, tmp_path, run_step):
    path = toy_recipe(env_params="{interrupt_at: 3, interrupts: 2}")
    interrupted = run_step([str(path), "-q"], cwd=tmp_path)
    assert interrupted.returncode == 130 and "Traceback" not in interrupted.stderr
    run_dir = tmp_path / "runs" / "toy"
    assert len(_results(run_dir)) == 2
    assert json.loads((run_dir / "metrics.json").read_text())["episodes"] == 2


def test_a_worker_that_dies_aborts_the_run_without_hanging(toy_recipe, tmp_path, run_step):
    path = toy_recipe(env_params="{kill_at: 2}", run="workers: 2")
    died = run_step([str(path), "-q"], cwd=tmp_path, timeout=120)
    assert died.returncode == 1, died.stderr
    assert "worker process died" in died.stderr and "--resume" in died.stderr
    assert "Traceback" not in died.stderr


def test_a_stage_that_fails_to_build_in_workers_is_reported(toy_recipe, tmp_path, run_step):
    path = toy_recipe(planner_params="{fail_build: true}", run="workers: 2")
    failed = run_step([str(path), "-q"], cwd=tmp_path, timeout=120)
    assert failed.returncode == 1
    assert "failed to build its stages" in failed.stderr and "planner weights are corrupt" in failed.stderr
    assert not (tmp_path / "runs" / "toy" / "results.jsonl").exists()


def test_a_stage_that_fails_to_build_leaves_no_run_folder(toy_recipe, tmp_path):
    path = toy_recipe(planner_params="{fail_build: true}")
    with pytest.raises(RuntimeError, match="corrupt"):
        run_file(path, show_progress=False)
    assert not (tmp_path / "runs" / "toy").exists()


def test_a_stage_missing_a_protocol_method_is_a_user_error_before_any_episode(toy_recipe, tmp_path, capsys):
    lazy = [f"plugins=['{TOY_PLUGIN}', '{BAD_PLUGINS / 'missing_method.py'}']", "planner.type=lazy"]
    with pytest.raises(UserError) as info:
        run_file(toy_recipe(), lazy, show_progress=False)
    assert "planner 'lazy'" in info.value.message and "without the method(s) decide" in info.value.message
    assert "give Lazy the method(s) decide" in info.value.hint and "Planner" in info.value.hint
    assert not (tmp_path / "runs" / "toy" / "results.jsonl").exists()
    assert main([str(toy_recipe()), *lazy, "-q"]) == 2
    err = capsys.readouterr().err
    assert "error: planner 'lazy'" in err and "hint: give Lazy" in err and "Traceback" not in err


def test_a_torn_last_line_is_ignored_and_repaired(toy_recipe, tmp_path):
    path = toy_recipe()
    first = run_file(path, ["run.episodes=2"], show_progress=False)
    results = first.run_dir / "results.jsonl"
    with open(results, "a") as fh:
        fh.write('{"episode_id": "grid-002", "task_')  # a write cut short by a kill
    resumed = run_file(path, ["run.episodes=4"], show_progress=False, resume=True)
    assert [r.episode_id for r in resumed.results] == ["grid-000", "grid-001", "grid-002", "grid-003"]
    assert len(_results(first.run_dir)) == 4


def test_workers_give_the_same_results_as_one_process(toy_recipe, tmp_path):
    path = toy_recipe(planner_params="{detour_probability: 0.3}", env_params="{episodes: 6}")
    one = run_file(path, [f"run.out_dir={tmp_path / 'one'}"], show_progress=False)
    two = run_file(path, [f"run.out_dir={tmp_path / 'two'}", "run.workers=2"], show_progress=False)
    strip = lambda rs: [{k: v for k, v in r.to_dict().items() if k not in WALL_CLOCK_FIELDS} for r in rs]  # noqa: E731
    assert strip(one.results) == strip(two.results)
    def drop(metrics: dict) -> dict:  # the wall-clock figures are the ones that may differ
        kept = {k: v for k, v in metrics.items() if k not in WALL_CLOCK_METRICS}
        if "by_task_type" in kept:
            kept["by_task_type"] = {t: drop(m) for t, m in kept["by_task_type"].items()}
        return kept

    assert drop(one.metrics) == drop(two.metrics)


def test_resume_lists_what_differs_and_keeps_the_first_provenance(toy_recipe, tmp_path):
    path = toy_recipe()
    first = run_file(path, ["run.episodes=2"], show_progress=False)
    started = json.loads((first.run_dir / "provenance.json").read_text())["started"]
    with pytest.raises(UserError, match="differs from its recipe.yaml at environment.params.size, seed"):
        run_file(path, ["run.episodes=3", "seed=9", "environment.params.size=7"], show_progress=False, resume=True)
    run_file(path, ["run.episodes=3"], show_progress=False, resume=True)
    provenance = json.loads((first.run_dir / "provenance.json").read_text())
    assert provenance["started"] == started and len(provenance["resumed"]) == 1


def test_resume_without_the_stored_recipe_is_refused(toy_recipe, tmp_path):
    first = run_file(toy_recipe(), ["run.episodes=2"], show_progress=False)
    (first.run_dir / "recipe.yaml").unlink()
    with pytest.raises(UserError, match="missing or unreadable"):
        run_file(toy_recipe(), show_progress=False, resume=True)


def test_an_out_dir_that_is_a_file_is_a_user_error(toy_recipe, tmp_path):
    (tmp_path / "taken").write_text("")
    with pytest.raises(UserError, match="is a file"):
        run_file(toy_recipe(), [f"run.out_dir={tmp_path / 'taken'}"], show_progress=False)
    with pytest.raises(UserError, match="cannot write the run folder"):
        run_file(toy_recipe(), [f"run.out_dir={tmp_path / 'taken' / 'sub'}"], show_progress=False)


def test_the_frozen_recipe_names_command_line_plugins_and_runs_elsewhere(tmp_path, write_recipe):
    from step_framework.runner import prepare, run_recipe

    toy = tmp_path.parent / "toy_copy.py"
    import shutil
    from pathlib import Path

    shutil.copy(Path(__file__).parent / "toy" / "toy_plugin.py", toy)
    path = write_recipe(
        f"name: p\nenvironment: {{type: toy_grid, params: {{episodes: 2}}}}\nplanner: {{type: toy_greedy}}\n"
        f"run: {{out_dir: '{tmp_path / 'first'}'}}\n"
    )
    plugins, loaded = prepare(path, [], extra_plugins=[str(toy)])
    first = run_recipe(plugins, loaded, show_progress=False)
    frozen = yaml.safe_load((first.run_dir / "recipe.yaml").read_text())
    assert frozen["plugins"] == [str(toy)]
    again = run_file(first.run_dir / "recipe.yaml", [f"run.out_dir={tmp_path / 'second'}"], show_progress=False)
    assert [r.steps for r in again.results] == [r.steps for r in first.results]


def test_stages_are_closed_in_every_process(toy_recipe, tmp_path, monkeypatch):
    monkeypatch.setenv("STEP_TEST_CLOSE_DIR", str(tmp_path))
    run_file(toy_recipe(), ["run.workers=2"], show_progress=False)
    closed = list(tmp_path.glob("closed-*"))
    assert len(closed) == 3  # the main process (which listed the split) and both workers


@pytest.mark.parametrize(("run", "expected"), [("workers: 1", 4), ("workers: 2", 2), ("workers: 2, threads: 3", 3)])
def test_factories_get_the_worker_thread_budget(toy_recipe, monkeypatch, run, expected):
    from step_framework import runner, threads

    contexts = []
    original = runner.BuildContext
    monkeypatch.setattr(runner, "BuildContext", lambda **fields: contexts.append(original(**fields)) or contexts[-1])
    monkeypatch.setattr(threads, "available_cores", lambda: 4)
    plugins, loaded = runner.prepare(toy_recipe(run=run))
    runner.build_stages(loaded.recipe, plugins)
    assert [c.threads for c in contexts] == [expected]


# --------------------------------------------------------------------------- one writer per run folder


def _step_run(path, cwd, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "step_framework", str(path), "-q", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_two_writers_started_together_one_runs_and_the_other_exits_2_naming_it(toy_recipe, tmp_path):
    path = toy_recipe(env_params="{reset_delay_s: 0.5}", run="workers: 2")
    first = _step_run(path, tmp_path)
    time.sleep(0.5)  # as someone who launches a job twice does
    second = _step_run(path, tmp_path)
    done = {p.pid: (p, *p.communicate(timeout=120)) for p in (first, second)}
    codes = sorted(p.returncode for p, _, _ in done.values())
    assert codes == [0, 2], [err for _, _, err in done.values()]
    (winner, _, _), (_, _, refused) = sorted(done.values(), key=lambda d: d[0].returncode)
    assert f"step-run pid {winner.pid} on host {socket.gethostname()}" in refused, refused
    assert "Traceback" not in refused
    ids = [r["episode_id"] for r in _results(tmp_path / "runs" / "toy")]
    assert sorted(ids) == [f"grid-{i:03d}" for i in range(6)]  # each episode once (two workers: in the order they ended)


def test_a_run_killed_while_it_holds_the_folder_does_not_block_its_resume(toy_recipe, tmp_path, run_step):
    path = toy_recipe(env_params="{reset_delay_s: 0.3}")
    holder = _step_run(path, tmp_path)
    results = tmp_path / "runs" / "toy" / "results.jsonl"
    deadline = time.monotonic() + 60
    while not (results.exists() and results.read_text().count("\n") >= 2) and time.monotonic() < deadline:
        time.sleep(0.05)
    holder.kill()  # SIGKILL: the lock file stays, the lock goes with the process
    holder.communicate()
    assert (tmp_path / "runs" / "toy" / ".lock").exists()
    resumed = run_step([str(path), "-q", "--resume"], cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    ids = [r["episode_id"] for r in _results(tmp_path / "runs" / "toy")]
    assert ids == [f"grid-{i:03d}" for i in range(6)]
    assert not (tmp_path / "runs" / "toy" / ".lock").exists()


# --------------------------------------------------------------------------- a full disk


def test_a_full_disk_is_one_clear_stop_and_resume_finishes_the_run(toy_recipe, tmp_path, capsys, fill_disk):
    path = toy_recipe()
    failed = fill_disk("results.jsonl", at=3)
    assert main([str(path), "-q"]) == 2
    err = capsys.readouterr().err
    run_dir = tmp_path / "runs" / "toy"
    assert failed[0] == str(run_dir / "results.jsonl")
    assert f"error: the disk is full: writing {run_dir / 'results.jsonl'} needs" in err
    assert "kept: 2 finished episode(s)" in err and "the 4 episode(s) left need about" in err
    assert "--resume" in err and "Traceback" not in err and err.count("error:") == 1
    assert sorted(p.name for p in run_dir.iterdir()) == ["metrics.json", "provenance.json", "recipe.yaml",
                                                         "results.jsonl", "run.log"]  # no .tmp, no .lock
    assert json.loads((run_dir / "metrics.json").read_text())["episodes"] == 2
    fill_disk("nothing", at=10**9)  # there is room again
    assert main([str(path), "-q", "--resume"]) == 0
    assert [r["episode_id"] for r in _results(run_dir)] == [f"grid-{i:03d}" for i in range(6)]


def test_a_full_disk_in_a_worker_process_stops_the_run_with_its_message(toy_recipe, tmp_path, capsys):
    path = toy_recipe(env_params="{disk_full_on: grid-003}", run="workers: 2")
    assert main([str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert "error: the disk is full: writing grid-003.bin needs 4.1 kB, and 0 B free there" in err, err
    assert "finished episode(s)" in err and "--resume" in err and "Traceback" not in err
    ids = [r["episode_id"] for r in _results(tmp_path / "runs" / "toy")]
    assert "grid-003" not in ids and len(ids) == len(set(ids))
