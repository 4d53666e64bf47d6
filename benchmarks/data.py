"""How fast the STEP-CoT data engine makes kept samples, and where its time goes.

Runs the data recipe (default ``recipes/data/stepcot.yaml``: the expert on ``train`` with the
template teacher, the rule judge and the Stream B skills) on its first episodes in this process,
with every part timed, and prints one line per episode, then

    datagen samples=<kept> episodes=<n> samples_per_s=<kept / the episodes' time> stream_a_pass=<kept / made>
    data_overhead ratio=<everything but the environment / the environment> env_ms_per_action=<x>
        overhead_ms_per_sample=<y> perception=<share> ... other=<share> clock=<wall|cpu>

The environment is its reset and steps with their pictures. The shares split the rest:
``perception`` (segmenter, mapper, markers), ``expert`` (the privileged planner), ``maps`` (the
map renderers, heading-up and north-up), ``keyframes`` (the planner input kept per decision),
``labels`` (eq. 9 and the histories), ``prompt`` (the planner prompt of a keyframe), ``teacher``,
``parse`` (reading the teacher's answer back: the consistency check), ``judge``, ``skills``
(Stream B), ``images`` (PNG encoding and writing) and ``writing`` (the samples' JSON lines and
the episode's file). An on-policy round (``data.onpolicy``) adds ``local_planner`` (the FMM
under the learner's marker choices), ``advice`` (the environment's expert advice from the
visited state) and ``explorer`` (the search teacher); there ``expert`` is the learner, the
recipe's planner. ``other`` is what none of them accounts for (the loop itself). A call made
inside another timed part counts to the inner part only. Compare ratios, not milliseconds.

    .venv/bin/python benchmarks/data.py [--episodes 12] [--clock wall|cpu] [--out DIR] [key=value ...]

``--out`` keeps the episodes' samples and images there (else a temporary folder is used).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

from timing import CLOCKS, Parts

from step_framework.loop import Limits
from step_framework.run_info import RunInfo
from step_framework.runner import SeededWorker, build_stages, close_stages, prepare
from step_plugins.data import observe, records, samples
from step_plugins.data.cli import validate_data
from step_plugins.data.collect import DataCollector
from step_plugins.data.params import DataRecipe

ROOT = Path(__file__).resolve().parent.parent
#: The shares printed, in order (``other`` last).
SHARES = ("perception", "expert", "maps", "keyframes", "labels", "prompt", "teacher", "parse", "judge", "skills",
          "images", "writing", "local_planner", "advice", "explorer")


def instrument(parts: Parts, built: Any) -> None:
    """Time the stages of ``built`` (before the collector is made from them) and the data engine's functions."""
    stage_parts = {"environment": ("env", ("reset", "step")), "segmenter": ("perception", ("segment",)),
                   "mapper": ("perception", ("update",)), "marker_prompter": ("perception", ("prompt",)),
                   "planner": ("expert", ("decide",)), "map_renderer": ("maps", ("render",)),
                   "local_planner": ("local_planner", ("plan",))}
    for kind, (part, methods) in stage_parts.items():
        stage = getattr(built, kind)
        for method in methods if stage is not None else ():
            parts.patch(stage, method, part)
    parts.patch(observe.KeyframeObserver, "_keyframe", "keyframes")
    parts.patch(observe.KeyframeObserver, "keyframes", "labels")
    parts.patch(samples, "read_answer", "parse")
    parts.patch(samples, "save_png", "images")
    parts.patch(samples, "write_atomic", "writing")
    parts.patch(records.Sample, "to_json", "writing")


def instrument_collector(parts: Parts, collector: DataCollector) -> None:
    """Time the collector's own components: teacher, judge, skills, prompts, the north-up map."""
    parts.patch(collector.teacher, "write", "teacher")
    if collector.judge is not None:
        parts.patch(collector.judge, "judge", "judge")
    for _, generator in collector.skills:
        parts.patch(generator, "generate", "skills")
    if collector.north_renderer is not None:
        parts.patch(collector.north_renderer, "render", "maps")
    parts.patch(collector.maker, "prompt", "prompt")
    if collector.onpolicy is not None:
        parts.patch(collector.labeller.environment, "expert_advice", "advice")
        parts.patch(collector.labeller.explorer, "decide", "explorer")


def overhead_line(totals: dict[str, float], actions: int, kept: int, clock: str) -> str:
    """``data_overhead ratio=<everything but the environment / the environment>`` with each part's share."""
    env, whole = totals.get("env", 0.0), totals.get("episodes", 0.0)
    overhead = whole - env
    named = {part: totals[part] for part in SHARES if part in totals}  # the parts this recipe runs
    named["other"] = overhead - sum(named.values())
    shares = " ".join(f"{part}={100 * s / overhead:.0f}%" for part, s in named.items()) if overhead > 0 else ""
    return (f"data_overhead ratio={overhead / env if env else float('nan'):.3f} "
            f"env_ms_per_action={1000 * env / max(actions, 1):.2f} "
            f"overhead_ms_per_sample={1000 * overhead / max(kept, 1):.2f} {shares} clock={clock}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--recipe", default=str(ROOT / "recipes" / "data" / "stepcot.yaml"))
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall", help="wall clock or this process's CPU time")
    parser.add_argument("--out", type=Path, default=None, help="keep the samples and images in this folder")
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. environment.params.split=valid_seen")
    args = parser.parse_args(argv)

    plugins, loaded = prepare(args.recipe, args.overrides, model=DataRecipe)
    validate_data(loaded, plugins.stages)
    recipe = loaded.recipe
    parts = Parts(CLOCKS[args.clock])
    built = build_stages(recipe, plugins)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "data"
        try:
            instrument(parts, built)
            collector = DataCollector(built, plugins.hook, RunInfo(recipe, out),
                                      Limits(recipe.run.max_steps, recipe.run.max_failed_actions, recipe.run.max_local_steps))
            instrument_collector(parts, collector)
            worker = SeededWorker(recipe, collector)
            actions = kept = made = kept_a = 0
            for episode in built.environment.episodes()[: args.episodes]:
                started = parts.clock()
                result = worker.run_episode(episode)
                parts.totals["episodes"] = parts.totals.get("episodes", 0.0) + parts.clock() - started
                data = result.extra.get("data", {})
                n = sum(data.get("kept", {}).values())
                actions, kept = actions + result.steps, kept + n
                made += data.get("candidates", {}).get("A/action", 0)
                kept_a += data.get("kept", {}).get("A/action", 0)
                print(f"# {episode.episode_id} {episode.task_type}: {'success' if result.success else 'fail'} "
                      f"steps={result.steps} samples={n} {result.duration_s:.2f}s" + (" ERROR" if result.error else ""))
                if result.error:
                    print(result.error, file=sys.stderr)
        finally:
            close_stages(built)
    seconds = parts.totals.get("episodes", 0.0)
    print(f"datagen samples={kept} episodes={args.episodes} samples_per_s={kept / seconds if seconds else 0.0:.1f} "
          f"stream_a_pass={kept_a / max(made, 1):.3f}")
    print(overhead_line(parts.totals, actions, kept, args.clock))
    return 0


if __name__ == "__main__":
    sys.exit(main())
