"""Local worker processes against Ray tasks: the same episodes, the same number of workers.

Runs the recipe's first N episodes (default: 24 of ``recipes/full.yaml``, 2 workers) once with
``run.backend: local`` and once with ``run.backend: ray`` (a local Ray instance), each into a
temporary folder, and prints one line per backend and Ray's overhead:

    executor backend=<local|ray> episodes_per_s=<N / episodes span> command_episodes_per_s=<N / whole
    command> startup_s=<command - episodes span> episodes=<n> workers=<n>
    executor ray_overhead_s_per_episode=<(ray span - local span) / N> ray_extra_startup_s=<...>

The episodes span runs from the first episode's start to the last one's end (``run.log``), so
start-up (Ray itself, worker processes, SAPIEN's first render) is left out of it and shown as
``startup_s``; this process imports the plugins before either run. Results are checked to be the
same on both backends (exit 1 if not). Episode times vary more than Ray's overhead on a busy
machine: run it on a quiet one, with N well above the number of workers.

    .venv/bin/python benchmarks/executors.py [--episodes 24] [--workers 2] [--recipe R] [key=value ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

from step_framework.runner import prepare, run_file

ROOT = Path(__file__).resolve().parent.parent
WALL_CLOCK = ("duration_s", "planner_latency_ms")


def _span_s(run_dir: Path) -> float:
    """First episode's start to last episode's end: the log stamps each episode as it ends."""
    stamps = [datetime.strptime(line[:23], "%Y-%m-%d %H:%M:%S,%f")
              for line in (run_dir / "run.log").read_text(encoding="utf-8").splitlines() if " INFO episode " in line]
    first = min(json.loads(line)["duration_s"] for line in (run_dir / "results.jsonl").read_text().splitlines())
    return (stamps[-1] - stamps[0]).total_seconds() + first


def _run(recipe: str, overrides: list[str], folder: Path) -> tuple[float, float, list[dict]]:
    """(command seconds, episodes span seconds, results without wall-clock fields)."""
    started = time.perf_counter()
    outcome = run_file(recipe, [*overrides, f"run.out_dir={folder}"], show_progress=False)
    command_s = time.perf_counter() - started
    results = [{k: v for k, v in r.to_dict().items() if k not in WALL_CLOCK} for r in outcome.results]
    return command_s, _span_s(folder), results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", default=str(ROOT / "recipes" / "full.yaml"))
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. environment.params.split=valid_seen")
    args = parser.parse_args(argv)
    common = [f"run.episodes={args.episodes}", f"run.workers={args.workers}", *args.overrides]
    prepare(args.recipe, common)  # this process imports the plugins before either backend is timed
    measured: dict[str, tuple[float, float, list[dict]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for backend in ("local", "ray"):
            measured[backend] = _run(args.recipe, [*common, f"run.backend={backend}"], Path(tmp) / backend)
    for backend, (command_s, span_s, results) in measured.items():
        n = len(results)
        print(f"executor backend={backend} episodes_per_s={n / span_s:.3f} command_episodes_per_s={n / command_s:.3f} "
              f"startup_s={command_s - span_s:.2f} episodes={n} workers={args.workers}")
    (local_cmd, local_span, local_results), (ray_cmd, ray_span, ray_results) = measured["local"], measured["ray"]
    print(f"executor ray_overhead_s_per_episode={(ray_span - local_span) / len(ray_results):.4f} "
          f"ray_extra_startup_s={(ray_cmd - ray_span) - (local_cmd - local_span):.2f} "
          f"same_results={ray_results == local_results}")
    return 0 if ray_results == local_results else 1


if __name__ == "__main__":
    sys.exit(main())
