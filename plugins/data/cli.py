"""``step-data``: make a STEP-CoT dataset from a recipe, export it for a trainer, report on it.

    step-data recipes/data/stepcot.yaml [KEY.PATH=VALUE ...] [--resume | --overwrite] [--backend ray]
    step-data export DATASET --format qwen|llamafactory|parquet [--out DIR] [--part train|heldout]
    step-data report DATASET [--tokenizer FOLDER_OR_HUB_ID]
    step-data aggregate ROUNDS      (re-write the aggregate of a folder of on-policy rounds)

Exit codes as ``step-run``: 0 done, 1 aborted, 2 a user error (bad recipe or arguments), 130
interrupted (what was written is kept; ``--resume`` continues).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import pydantic

from step_framework.cli import (
    EXIT_EPISODE_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    CommandParser,
    add_recipe_arguments,
    executor_overrides,
    run_command,
)
from step_framework.errors import UserError
from step_framework.folder_lock import FolderLock
from step_framework.recipe import LoadedRecipe, validation_error

from .params import DataRecipe

COMMANDS = ("export", "report", "aggregate")


def _run_parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="step-data", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                     allow_abbrev=False)
    add_recipe_arguments(parser, recipe_help="data recipe YAML file (or: export, report, aggregate)",
                         resume_help="continue a dataset folder, skipping finished episodes",
                         overwrite_help="start an existing dataset folder again")
    return parser


def validate_data(loaded: LoadedRecipe, registry: Any) -> None:
    """Check the ``data:`` components and the planner before any episode runs."""
    recipe = loaded.recipe
    assert isinstance(recipe, DataRecipe)
    if recipe.data.onpolicy is not None:
        _validate_onpolicy(loaded, registry)
    else:
        planner = registry.get("planner", recipe.planner.type)
        if not planner.privileged:
            raise UserError(
                f"{loaded.origin_of(('planner', 'type'))}: planner.type: step-data distils expert trajectories, but "
                f"planner '{recipe.planner.type}' is not a privileged expert",
                hint="use `planner: {type: expert}`, or name the learner of an on-policy round in data.onpolicy",
            )
        if recipe.task_decomposer is not None:
            raise UserError(
                f"{loaded.origin_of(('task_decomposer', 'type'))}: task_decomposer.type: step-data follows the "
                f"episode's ground-truth subgoals, but decomposer '{recipe.task_decomposer.type}' would set the "
                "subgoals the episode loop ends on",
                hint="set `task_decomposer: null`",
            )
    d = recipe.data
    named = [("teacher", ("data", "teacher"), d.teacher)]
    if d.judge is not None:
        named.append(("judge", ("data", "judge"), d.judge))
    named += [("skill", ("data", "skills", str(i)), c) for i, c in enumerate(d.skills)]
    for kind, path, config in named:
        where = f"{loaded.origin_of(path + ('type',))}: {'.'.join(path)}.type: "
        spec = registry.get(kind, config.type, where=where)
        try:
            spec.params.model_validate(config.params)
        except pydantic.ValidationError as exc:
            raise validation_error(exc, loaded.origins, str(loaded.source.resolve()), path + ("params",)) from None


def _validate_onpolicy(loaded: LoadedRecipe, registry: Any) -> None:
    """An on-policy round: the planner is the learner, the loop follows a decomposer's subgoals
    (the environment aligns another one than the oracle with the episode's own), and the search
    teacher is not privileged."""
    recipe = loaded.recipe
    assert isinstance(recipe, DataRecipe) and recipe.data.onpolicy is not None
    if registry.get("planner", recipe.planner.type).privileged:
        raise UserError(
            f"{loaded.origin_of(('planner', 'type'))}: planner.type: in an on-policy round (data.onpolicy) the "
            f"planner is the learner that drives, but '{recipe.planner.type}' is a privileged expert (the teacher "
            "is built in)",
            hint="name the learner, e.g. `planner: {type: step_lite, params: {weights: ...}}`",
        )
    if recipe.task_decomposer is None:
        raise UserError(
            f"{loaded.source}: task_decomposer: an on-policy round labels each state for the subgoal the learner "
            "works on, so the loop needs a decomposer",
            hint="set `task_decomposer: {type: oracle}` (the episode's own subgoals) or the one the learner is "
                 "evaluated with, e.g. `{type: rules}`",
        )
    if recipe.marker_prompter is not None and recipe.local_planner is None:
        raise UserError(
            f"{loaded.source}: local_planner: the view shows markers but no local planner walks to them",
            hint="set `local_planner: {type: fmm}`",
        )
    explorer = recipe.data.onpolicy.explorer
    path = ("data", "onpolicy", "explorer")
    where = f"{loaded.origin_of(path + ('type',))}: data.onpolicy.explorer.type: "
    spec = registry.get("planner", explorer.type, where=where)
    if spec.privileged:
        raise UserError(
            f"{where}'{explorer.type}' is privileged, but the search teacher labels the states where the target is "
            "unknown: its labels must not depend on where the target really is",
            hint="use a planner that is not privileged, e.g. `{type: heuristic, params: {navigate: false}}`",
        )
    try:
        spec.params.model_validate(explorer.params)
    except pydantic.ValidationError as exc:
        raise validation_error(exc, loaded.origins, str(loaded.source.resolve()), path + ("params",)) from None


def make(argv: Sequence[str], out: TextIO, err: TextIO) -> int:
    from step_framework.cli import format_metrics
    from step_framework.runner import prepare, run_recipe

    from .collect import DataCollector
    from .dataset import aggregate_rounds, assemble

    args = _run_parser().parse_intermixed_args(argv)
    plugins, loaded = prepare(args.recipe, [*args.overrides, *executor_overrides(args)], args.plugins, model=DataRecipe)
    validate_data(loaded, plugins.stages)
    if args.print_recipe:
        out.write(loaded.to_yaml())
        return EXIT_OK
    recipe = loaded.recipe
    assert isinstance(recipe, DataRecipe)
    with FolderLock(recipe.out_dir, command="step-data"):  # held across the episodes and the assembly
        outcome = run_recipe(plugins, loaded, job=DataCollector, resume=args.resume, overwrite=args.overwrite,
                             fail_fast=args.fail_fast, show_progress=not args.quiet, argv=["step-data", *argv])
        manifest = assemble(
            outcome.run_dir, [r.episode_id for r in outcome.results], {r.episode_id: r for r in outcome.results},
            heldout_fraction=recipe.data.heldout_fraction, seed=recipe.seed, shard_samples=recipe.data.shard_samples,
            recipe=loaded.to_dict(), complete=not outcome.interrupted and outcome.failed_fast is None,
        )
    out.write(format_metrics(outcome.metrics) + "\n")
    out.write(summary(manifest) + "\n")
    out.write(f"dataset folder: {outcome.run_dir}\n")
    if recipe.rounds_dir is not None:
        with FolderLock(recipe.rounds_dir, command="step-data"):
            aggregate = aggregate_rounds(recipe.rounds_dir)
        out.write(rounds_summary(aggregate) + "\n")
        out.write(f"aggregate of the rounds: {recipe.rounds_dir}\n")
    if outcome.failed_fast is not None:
        err.write(f"episode {outcome.failed_fast.episode_id} raised (--fail-fast):\n{outcome.failed_fast.error}")
        return EXIT_EPISODE_FAILED
    if outcome.interrupted:
        err.write(f"interrupted: finished episodes are kept in {outcome.run_dir}; continue with --resume\n")
        return EXIT_INTERRUPTED
    return EXIT_OK


def summary(manifest: dict[str, Any]) -> str:
    """Samples kept per part and type, and Stream A's pass rate."""
    lines = ["samples kept:"]
    for part, counts in manifest["counts"].items():
        total = sum(counts.values())
        listed = ", ".join(f"{k} {v}" for k, v in counts.items()) or "none"
        lines.append(f"  {part:8} {total:7d}  ({listed})")
    made = manifest["candidates"].get("A/action", 0)
    rejected = sum(manifest["rejections"].values())
    if made:
        lines.append(f"Stream A validation: {made - rejected}/{made} passed ({100 * (made - rejected) / made:.1f} %); "
                     f"rejected by reason: {manifest['rejections'] or 'none'}")
    return "\n".join(lines)


def rounds_summary(manifest: dict[str, Any]) -> str:
    """The rounds an aggregate holds, and its on-policy counts."""
    lines = ["rounds: " + ", ".join(f"{r['folder']} ({r['episodes']} episodes, {r['samples']} samples"
                                    f"{'' if r['complete'] else ', incomplete'})" for r in manifest["rounds"])]
    counts = manifest.get("onpolicy", {})
    if counts:
        lines.append("on-policy decisions: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    lines.append(f"aggregate: train {manifest['samples']['train']}, heldout {manifest['samples']['heldout']} samples")
    return "\n".join(lines)


def aggregate(argv: Sequence[str], out: TextIO) -> int:
    from .dataset import aggregate_rounds

    parser = CommandParser(prog="step-data aggregate", allow_abbrev=False,
                           description="Write the aggregate of the round-NN folders of a folder of on-policy rounds.")
    parser.add_argument("rounds", type=Path, help="the folder of the rounds (an on-policy recipe's run.out_dir)")
    args = parser.parse_args(argv)
    with FolderLock(args.rounds, command="step-data aggregate"):
        manifest = aggregate_rounds(args.rounds)
    out.write(rounds_summary(manifest) + f"\naggregate of the rounds: {args.rounds}\n")
    return EXIT_OK


def export(argv: Sequence[str], out: TextIO) -> int:
    from .exporters import EXPORTERS

    parser = CommandParser(prog="step-data export", allow_abbrev=False,
                     description="Write a dataset in the format a trainer reads.")
    parser.add_argument("dataset", type=Path, help="dataset folder made by step-data")
    parser.add_argument("--format", required=True, choices=sorted(EXPORTERS), help="target trainer format")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default DATASET/exports/FORMAT)")
    parser.add_argument("--part", choices=["train", "heldout"], default=None, help="one part only (default both)")
    args = parser.parse_args(argv)
    _require_dataset(args.dataset)
    report = EXPORTERS[args.format](args.dataset, args.out or args.dataset / "exports" / args.format, args.part)
    out.write(f"{args.format}: {report.samples} samples -> {report.out}\n  {report.note}\n")
    return EXIT_OK


def report(argv: Sequence[str], out: TextIO) -> int:
    from .stats import compute_stats, write_report

    parser = CommandParser(prog="step-data report", allow_abbrev=False,
                     description="Statistics of a dataset shaped like the paper's Tab. 1 (Markdown and PNG).")
    parser.add_argument("dataset", type=Path, help="dataset folder made by step-data")
    parser.add_argument("--tokenizer", default=None, help="tokenizer folder or hub id for exact text token counts")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: the dataset folder)")
    args = parser.parse_args(argv)
    _require_dataset(args.dataset)
    markdown, chart = write_report(compute_stats(args.dataset, args.tokenizer), args.out or args.dataset)
    out.write(f"wrote {markdown} and {chart}\n")
    return EXIT_OK


def _require_dataset(path: Path) -> None:
    from .records import MANIFEST_FILE

    if not (path / MANIFEST_FILE).is_file():
        raise UserError(f"{path} is not a dataset folder (no {MANIFEST_FILE})",
                        hint="name a folder made by `step-data RECIPE.yaml` (its run.out_dir)")


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``step-data``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out = out or sys.stdout
    err = err or sys.stderr

    def body() -> int:
        if not argv:
            raise UserError("no recipe given", hint="step-data RECIPE.yaml [KEY.PATH=VALUE ...]; see step-data --help")
        if argv[0] == "export":
            return export(argv[1:], out)
        if argv[0] == "report":
            return report(argv[1:], out)
        if argv[0] == "aggregate":
            return aggregate(argv[1:], out)
        return make(argv, out, err)

    return run_command(body, err)


if __name__ == "__main__":
    sys.exit(main())
