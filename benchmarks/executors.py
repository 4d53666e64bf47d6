"""Episodes per second for several executor settings, run one after another in one sitting.

Runs the recipe's first N episodes (default: 24 of ``recipes/full.yaml``) once per setting, each
into a temporary folder. A setting is ``BACKEND:WORKERS`` or ``BACKEND:WORKERS:THREADS``
(``run.backend``, ``run.workers``, ``run.threads``); the default compares one local worker, two
local workers and two Ray workers. One line per setting:

    executor setting=<s> episodes_per_s=<N / episodes span> command_episodes_per_s=<N / whole command>
    startup_s=<command - span> cpu_s=<CPU seconds of this process and its children> tail_s=<...> episodes=<n>

then, against the first setting, ``speedup`` (episodes span and whole command), and for each Ray
setting beside a local one with the same workers, Ray's overhead per episode and extra start-up.

The episodes span runs from the first episode's start to the last one's end (``run.log``), so
start-up (Ray itself, worker processes, building the stages) is left out of it. ``cpu_s``
counts this process and the worker processes it waited for (local workers; Ray's workers are
not its children, so a Ray setting shows less than it used). ``tail_s`` is
how long the last episode ran alone after every other had finished: time a second worker sat
idle. Results are checked to be the same in every setting (exit 1 if not). Episode times vary
with load: run it on a quiet machine, with N well above the number of workers.

    .venv/bin/python benchmarks/executors.py [--episodes 24] [--recipe R] [--settings local:1 local:2 ray:2] [key=value ...]
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

from step_framework.runner import prepare, run_file

ROOT = Path(__file__).resolve().parent.parent
WALL_CLOCK = ("duration_s", "planner_latency_ms")


@dataclass
class Measured:
    command_s: float
    span_s: float
    tail_s: float
    cpu_s: float
    results: list[dict]


def _episode_windows(run_dir: Path) -> list[tuple[datetime, datetime]]:
    """(start, end) of each episode: the log stamps an episode as it ends, the record holds its duration."""
    ends = [datetime.strptime(line[:23], "%Y-%m-%d %H:%M:%S,%f")
            for line in (run_dir / "run.log").read_text(encoding="utf-8").splitlines() if " INFO episode " in line]
    durations = [json.loads(line)["duration_s"] for line in (run_dir / "results.jsonl").read_text().splitlines()]
    return [(end - timedelta(seconds=d), end) for end, d in zip(ends, durations)]


def _cpu_s() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _run(recipe: str, overrides: list[str], folder: Path) -> Measured:
    cpu, started = _cpu_s(), time.perf_counter()
    outcome = run_file(recipe, [*overrides, f"run.out_dir={folder}"], show_progress=False)
    command_s, cpu_s = time.perf_counter() - started, _cpu_s() - cpu
    windows = _episode_windows(folder)
    first, last = min(s for s, _ in windows), max(e for _, e in windows)
    ends = sorted(e for _, e in windows)
    tail = (ends[-1] - ends[-2]).total_seconds() if len(ends) > 1 else 0.0
    results = [{k: v for k, v in r.to_dict().items() if k not in WALL_CLOCK} for r in outcome.results]
    return Measured(command_s, (last - first).total_seconds(), tail, cpu_s, results)


def _overrides(setting: str) -> list[str]:
    parts = setting.split(":")
    if len(parts) not in (2, 3) or parts[0] not in ("local", "ray"):
        raise SystemExit(f"setting {setting!r}: write BACKEND:WORKERS or BACKEND:WORKERS:THREADS, BACKEND local or ray")
    out = [f"run.backend={parts[0]}", f"run.workers={parts[1]}"]
    return out + ([f"run.threads={parts[2]}"] if len(parts) == 3 else [])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", default=str(ROOT / "recipes" / "full.yaml"))
    parser.add_argument("--episodes", type=int, default=24)
    parser.add_argument("--settings", nargs="+", default=["local:1", "local:2", "ray:2"])
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. environment.params.split=valid_seen")
    args = parser.parse_args(argv)
    common = [f"run.episodes={args.episodes}", *args.overrides]
    prepare(args.recipe, common)  # this process imports the plugins before any setting is timed
    measured: dict[str, Measured] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for index, setting in enumerate(args.settings):
            measured[setting] = m = _run(args.recipe, [*common, *_overrides(setting)], Path(tmp) / str(index))
            n = len(m.results)
            print(f"executor setting={setting} episodes_per_s={n / m.span_s:.4f} "
                  f"command_episodes_per_s={n / m.command_s:.4f} startup_s={m.command_s - m.span_s:.2f} "
                  f"cpu_s={m.cpu_s:.1f} tail_s={m.tail_s:.1f} episodes={n}", flush=True)
    base_name, base = next(iter(measured.items()))
    for setting, m in list(measured.items())[1:]:
        print(f"executor speedup setting={setting} over={base_name} episodes={base.span_s / m.span_s:.3f} "
              f"command={base.command_s / m.command_s:.3f}")
    for setting, m in measured.items():
        local = measured.get(setting.replace("ray:", "local:", 1))
        if setting.startswith("ray:") and local is not None:
            print(f"executor ray_overhead setting={setting} s_per_episode={(m.span_s - local.span_s) / len(m.results):.4f} "
                  f"extra_startup_s={(m.command_s - m.span_s) - (local.command_s - local.span_s):.2f}")
    same = all(m.results == base.results for m in measured.values())
    print(f"executor same_results={same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
