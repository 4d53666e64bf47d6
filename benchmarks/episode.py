"""Where a decision step's time goes, and how long an episode takes, for a recipe.

Runs a few episodes of a recipe (default ``recipes/full.yaml``) with every stage wrapped in a
timer, then prints one line per part — ``<part> median_ms=<x> p90_ms=<y>`` for env, segmenter,
markers, mapper, map_renderer, planner, local_planner and ``decision_step`` (from one planner
call to the next: the decision, its execution, the perception after each action, and the
markers and map rendering for the next call) — and
``episode median_s=<x>``. A part's time in a decision step is the sum of its calls in that step.
The last line is ``loop_overhead ratio=<r>``: everything but the environment (the stages and the
loop itself) over the environment's own time (reset and steps with their pictures), on the same
episodes, with each part's share of the overhead. Compare ratios, not milliseconds: absolute
times move between days on shared machines. ``--clock cpu`` times with this process's CPU time
(all its threads: the software renderer's too) instead of the wall clock, which on a machine
shared with other jobs also counts the time a part waited for a core.

    .venv/bin/python benchmarks/episode.py [--recipe recipes/full.yaml] [--episodes 5] [--clock wall|cpu] [key=value ...]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from timing import CLOCKS

from step_framework.loop import EpisodeRunner, Limits, Stages
from step_framework.run_info import RunInfo
from step_framework.runner import build_stages, close_stages, prepare
from step_framework.seeding import seed_everything

#: Stage attribute -> (printed part, the methods timed).
PARTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "environment": ("env", ("reset", "step")),
    "segmenter": ("segmenter", ("segment",)),
    "marker_prompter": ("markers", ("prompt",)),
    "mapper": ("mapper", ("update",)),
    "map_renderer": ("map_renderer", ("render",)),
    "planner": ("planner", ("decide",)),
    "local_planner": ("local_planner", ("plan",)),
}


class Clock:
    """Accumulates time per part inside the current decision step."""

    now = staticmethod(time.perf_counter)

    def __init__(self) -> None:
        self.current: dict[str, float] = defaultdict(float)
        self.steps: list[dict[str, float]] = []
        self.step_started: float | None = None

    def close_step(self, now: float) -> None:
        if self.step_started is not None:
            self.current["decision_step"] = (now - self.step_started) * 1000.0
            self.steps.append(dict(self.current))
        self.current = defaultdict(float)
        self.step_started = now


class Timed:
    """Forwards every attribute to ``stage``; the named methods add their time to ``part``."""

    def __init__(self, stage: Any, part: str, methods: tuple[str, ...], clock: Clock) -> None:
        self._stage, self._part, self._methods, self._clock = stage, part, methods, clock

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._stage, name)
        if name not in self._methods:
            return value

        def timed(*args: Any, **kwargs: Any) -> Any:
            started = self._clock.now()
            try:
                return value(*args, **kwargs)
            finally:
                self._clock.current[self._part] += (self._clock.now() - started) * 1000.0

        return timed


def _stats(values: list[float]) -> tuple[float, float]:
    return float(np.median(values)), float(np.percentile(values, 90))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--recipe", default="recipes/full.yaml")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall", help="wall clock or this process's CPU time")
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. planner.type=expert")
    args = parser.parse_args(argv)

    plugins, loaded = prepare(args.recipe, args.overrides)
    recipe = loaded.recipe
    clock = Clock()
    clock.now = CLOCKS[args.clock]  # type: ignore[method-assign]
    built = build_stages(recipe, plugins)
    wrapped = {
        kind: (Timed(stage, *PARTS[kind], clock) if stage is not None and kind in PARTS else stage)
        for kind, stage in vars(built).items()
    }
    stages = Stages(**wrapped)
    out = Path(recipe.out_dir) / "benchmark"
    run = RunInfo(recipe, out)
    limits = Limits(recipe.run.max_steps, recipe.run.max_failed_actions, recipe.run.max_local_steps)

    # The loop asks the planner once per decision step: mark a boundary before each call.
    planner = stages.planner
    original_decide = planner.decide

    def decide(planner_input: Any) -> Any:
        clock.close_step(clock.now())
        return original_decide(planner_input)

    planner.decide = decide  # type: ignore[method-assign]
    runner = EpisodeRunner(stages, plugins.hook, run, limits)
    episodes = built.environment.episodes()[: args.episodes]
    durations: list[float] = []
    actions = 0
    summaries: list[str] = []
    try:
        for episode in episodes:
            seed_everything(episode.seed)
            clock.step_started = None
            result = runner.run_episode(episode)
            clock.close_step(clock.now())
            clock.step_started = None
            durations.append(result.duration_s)
            actions += result.steps
            summaries.append(
                f"# {episode.episode_id} {episode.task_type}: {'success' if result.success else 'fail'} "
                f"steps={result.steps} calls={result.planner_calls} {result.duration_s:.2f}s"
                + (" ERROR" if result.error else "")
            )
            if result.error:
                print(result.error, file=sys.stderr)
    finally:
        close_stages(built)

    for line in summaries:
        print(line)
    parts = [part for part, _ in PARTS.values()] + ["decision_step"]
    for part in parts:
        values = [step.get(part, 0.0) for step in clock.steps]
        if not values:
            continue
        median, p90 = _stats(values)
        print(f"{part} median_ms={median:.2f} p90_ms={p90:.2f}")
    print(f"episode median_s={statistics.median(durations) if durations else 0.0:.2f}")
    print(overhead_line(clock.steps, actions) + f" clock={args.clock}")
    return 0


def overhead_line(steps: list[dict[str, float]], actions: int) -> str:
    """``loop_overhead ratio=<everything but the environment / the environment>``, per low-level
    action, with each part's share of that overhead (the loop itself is what no stage accounts for)."""
    total = {part: sum(step.get(part, 0.0) for step in steps) for part, _ in PARTS.values()}
    whole = sum(step.get("decision_step", 0.0) for step in steps)
    env = total.pop("env")
    overhead = whole - env
    total["loop"] = overhead - sum(total.values())
    per_action = max(actions, 1)
    shares = " ".join(f"{part}={100 * ms / overhead:.0f}%" for part, ms in total.items()) if overhead > 0 else ""
    return (f"loop_overhead ratio={overhead / env if env else float('nan'):.3f} env_ms_per_action={env / per_action:.2f} "
            f"stages_ms_per_action={overhead / per_action:.2f} {shares}")


if __name__ == "__main__":
    raise SystemExit(main())
