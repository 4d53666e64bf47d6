"""Episodes per second for several executor settings, run one after another in one sitting.

Runs the recipe's first N episodes (default: 24 of ``recipes/full.yaml``) once per setting and
round, each into a temporary folder; rounds cycle through the settings, so a machine whose speed
drifts slows every setting alike. A setting is ``BACKEND:WORKERS`` or ``BACKEND:WORKERS:THREADS``
(``run.backend``, ``run.workers``, ``run.threads``); the default compares one local worker, two
local workers and two Ray workers. One line per setting and round:

    executor setting=<s> round=<r> command_s=<whole command> episodes_per_s=<N / command_s>
    startup_s=<command start to the first result, less that episode's time> tail_s=<...> cpu_s=<...>

then, per setting, the median over rounds and its ``speedup`` over the first setting, and for
each Ray setting beside a local one with the same workers, Ray's overhead per episode and
extra start-up (from the medians).

Times come from this process's monotonic clock, which stops while the machine is paused; the
results' arrival times are taken as the runner logs them. ``tail_s`` is how long the last
episode ran alone after every other had finished: time another worker sat idle. ``cpu_s``
counts this process and the local worker processes it waited for (Ray's workers are not its
children). Results are checked to be the same in every run (exit 1 if not). Episode times vary
with load: use a quiet machine, N well above the number of workers, and several rounds.

    .venv/bin/python benchmarks/executors.py [--episodes 24] [--rounds 1] [--recipe R]
        [--settings local:1 local:2 ray:2] [key=value ...]
"""

from __future__ import annotations

import argparse
import logging
import resource
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from step_framework.runner import prepare, run_file
from step_framework.types import WALL_CLOCK_FIELDS

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Measured:
    command_s: float
    startup_s: float
    tail_s: float
    cpu_s: float
    results: list[dict]


class _Arrivals(logging.Handler):
    """Notes this process's monotonic time when the runner logs a finished episode."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.times: list[float] = []
        self.first_id: str | None = None

    def emit(self, record: logging.LogRecord) -> None:
        if record.msg.startswith("episode ") and record.levelno == logging.INFO:
            self.times.append(time.perf_counter())
            if self.first_id is None:
                self.first_id = str(record.args[0])


def _cpu_s() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _run(recipe: str, overrides: list[str], folder: Path) -> Measured:
    arrivals = _Arrivals()
    logger = logging.getLogger("step_framework.run")
    logger.addHandler(arrivals)
    try:
        cpu, started = _cpu_s(), time.perf_counter()
        outcome = run_file(recipe, [*overrides, f"run.out_dir={folder}"], show_progress=False)
        command_s, cpu_s = time.perf_counter() - started, _cpu_s() - cpu
    finally:
        logger.removeHandler(arrivals)
    results = [r.to_dict() for r in outcome.results]
    times = arrivals.times
    first_duration = next((r["duration_s"] for r in results if r["episode_id"] == arrivals.first_id), 0.0)
    startup = times[0] - started - first_duration if times else 0.0
    tail = times[-1] - times[-2] if len(times) > 1 else 0.0
    same = [{k: v for k, v in r.items() if k not in WALL_CLOCK_FIELDS} for r in results]
    return Measured(command_s, startup, tail, cpu_s, same)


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
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--settings", nargs="+", default=["local:1", "local:2", "ray:2"])
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. environment.params.split=valid_seen")
    args = parser.parse_args(argv)
    common = [f"run.episodes={args.episodes}", *args.overrides]
    prepare(args.recipe, common)  # this process imports the plugins before any setting is timed
    measured: dict[str, list[Measured]] = {s: [] for s in args.settings}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            for index, setting in enumerate(args.settings):
                m = _run(args.recipe, [*common, *_overrides(setting)], Path(tmp) / f"{round_}-{index}")
                measured[setting].append(m)
                print(f"executor setting={setting} round={round_} command_s={m.command_s:.1f} "
                      f"episodes_per_s={len(m.results) / m.command_s:.4f} startup_s={m.startup_s:.2f} "
                      f"tail_s={m.tail_s:.1f} cpu_s={m.cpu_s:.1f}", flush=True)
    median = {s: statistics.median(m.command_s for m in runs) for s, runs in measured.items()}
    startup = {s: statistics.median(m.startup_s for m in runs) for s, runs in measured.items()}
    base = args.settings[0]
    for setting in args.settings:
        print(f"executor median setting={setting} command_s={median[setting]:.1f} "
              f"episodes_per_s={args.episodes / median[setting]:.4f} speedup_over_{base}={median[base] / median[setting]:.3f}")
    for setting in args.settings:
        local = setting.replace("ray:", "local:", 1)
        if setting.startswith("ray:") and local in median:
            print(f"executor ray_overhead setting={setting} "
                  f"s_per_episode={(median[setting] - startup[setting] - median[local] + startup[local]) / args.episodes:.4f} "
                  f"extra_startup_s={startup[setting] - startup[local]:.2f}")
    reference = measured[base][0].results
    same = all(m.results == reference for runs in measured.values() for m in runs)
    print(f"executor same_results={same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
