"""Executors: Ray gives the results local processes give, survives a worker killed mid-sweep, and
is refused clearly when it cannot be used (toy grid world; one local Ray instance for the module).

CI installs the ``dev`` extra, which holds ``ray``: a missing ray fails here, it is never skipped."""

from __future__ import annotations

import io
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import ray

from step_framework import sweep_cli
from step_framework.cli import main
from step_framework.metrics import WALL_CLOCK_METRICS
from step_framework.runner import RunOutcome, run_file
from step_framework.types import WALL_CLOCK_FIELDS

TOY = Path(__file__).resolve().parent / "toy"
OBSERVER = TOY / "observer_plugin.py"


def _comparable(outcome: RunOutcome) -> tuple[list[dict], dict]:
    """Results and metrics without wall-clock figures (the only ones that may differ run to run)."""

    def metrics(m: dict) -> dict:
        kept = {k: v for k, v in m.items() if k not in WALL_CLOCK_METRICS}
        kept["by_task_type"] = {t: metrics(sub) for t, sub in m.get("by_task_type", {}).items()}
        return kept

    timeless = [{k: v for k, v in r.to_dict().items() if k not in WALL_CLOCK_FIELDS}
                for r in outcome.results]
    return timeless, metrics(outcome.metrics)


def _ids(run_dir: Path) -> list[str]:
    return [json.loads(line)["episode_id"] for line in (run_dir / "results.jsonl").read_text().splitlines()]


# --------------------------------------------------------------------------- without a Ray session
# (first in the file: the module's Ray session, once open, would be used instead of --address)


def test_backend_ray_without_ray_installed_exits_2_naming_the_fix(toy_recipe, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    assert main([str(toy_recipe()), "-q", "--backend", "ray"]) == 2
    err = capsys.readouterr().err
    assert "run.backend: ray (--backend ray) needs the ray package" in err and "pip install -e .[ray]" in err
    assert "Traceback" not in err and not (tmp_path / "runs" / "toy").exists()


def test_an_address_nothing_answers_on_or_without_ray_is_a_user_error(toy_recipe, tmp_path, capsys):
    assert not ray.is_initialized()
    assert main([str(toy_recipe()), "-q", "--backend", "ray", "--address", "127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert "cannot join the Ray cluster at '127.0.0.1:1'" in err and "ray start --head" in err
    assert main([str(toy_recipe()), "-q", "--address", "127.0.0.1:1"]) == 2  # an address, but local processes
    assert "set run.backend: ray (--backend ray)" in capsys.readouterr().err
    assert not (tmp_path / "runs" / "toy").exists()


# --------------------------------------------------------------------------- on a local Ray instance


@pytest.fixture(scope="module")
def ray_instance(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A local Ray instance with 2 CPUs; its workers log observer events to the returned file."""
    log = tmp_path_factory.mktemp("observer") / "events.jsonl"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("STEP_TEST_OBSERVER_LOG", str(log))  # before ray.init: its workers inherit it
        ray.init(num_cpus=2, include_dashboard=False, logging_level="warning")
        try:
            yield log
        finally:
            ray.shutdown()


def test_ray_gives_the_results_and_metrics_of_local_processes(ray_instance, toy_recipe, tmp_path):
    path = toy_recipe(planner_params="{detour_probability: 0.3}", env_params="{episodes: 6}")
    plugins = f"plugins=['{TOY / 'toy_plugin.py'}', '{OBSERVER}']"
    local = run_file(path, [f"run.out_dir={tmp_path / 'local'}", plugins], show_progress=False)
    on_ray = run_file(path, [f"run.out_dir={tmp_path / 'ray'}", "run.backend=ray", "run.workers=2", plugins],
                      show_progress=False)
    assert _comparable(on_ray) == _comparable(local)
    # each Ray worker process built the stages once and kept them for its next episodes
    events = [json.loads(line) for line in ray_instance.read_text().splitlines()]
    built = [e for e in events if e["event"] == "run_start" and e["worker"] != 0]
    episodes_by_pid: dict[int, int] = {}
    for e in events:
        if e["event"] == "episode_start" and e["pid"] != os.getpid():
            episodes_by_pid[e["pid"]] = episodes_by_pid.get(e["pid"], 0) + 1
    assert 1 <= len(built) <= 2 and len({e["pid"] for e in built}) == len(built)
    assert sum(episodes_by_pid.values()) == 6 and max(episodes_by_pid.values()) >= 3


def test_a_ray_worker_killed_mid_sweep_is_retried_and_nothing_is_lost_or_repeated(ray_instance, toy_recipe, tmp_path):
    toy_recipe(planner_params="{detour_probability: 0.3}", env_params="{episodes: 6}")
    marker = tmp_path / "died-once"
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"""
name: s
out_dir: {tmp_path / 'out'}
overrides: [run.workers=2]
cells:
  - {{name: killed, recipe: toy.yaml, overrides: [environment.params.die_once_on=grid-002,
                                                   "environment.params.die_marker={marker}"]}}
  - {{name: calm, recipe: toy.yaml}}
""")
    out, err = io.StringIO(), io.StringIO()
    assert sweep_cli.main([str(sweep), "-q", "--backend", "ray"], out=out, err=err) == 0, err.getvalue()
    assert marker.exists(), "the Ray worker running grid-002 was never killed"
    expected = [f"grid-{i:03d}" for i in range(6)]
    for cell in ("killed", "calm"):
        ids = _ids(tmp_path / "out" / cell)
        assert sorted(ids) == expected and len(ids) == len(set(ids)), (cell, ids)
    killed, calm = (run_file(tmp_path / "out" / cell / "recipe.yaml", show_progress=False, resume=True)
                    for cell in ("killed", "calm"))
    assert killed.metrics["complete"] and killed.metrics["errors"] == 0
    assert _comparable(killed) == _comparable(calm)
