"""``step-train``: run a training recipe with the trainer its ``trainer:`` names (``vlm``, the
default, fine-tunes a Qwen2.5-VL or STEP checkpoint on STEP-CoT data; ``step_lite`` trains STEP-lite).
Trainers are found in the registry (kind ``trainer``), so any installed plugin can add one.

    step-train recipes/train/tiny.yaml model=PATH data.datasets=[DATASET] [KEY.PATH=VALUE ...]
    step-train RECIPE.yaml --resume          continue from the newest checkpoint (exactly)
    step-train RECIPE.yaml --overwrite       start the run folder again
    torchrun --nproc_per_node=8 -m step_plugins.learning.train_cli RECIPE.yaml ...     (DDP / FSDP)

The run folder (``out_dir``, default runs/train/<name>) holds recipe.yaml, provenance.json,
train.jsonl (a line per optimiser step, plus eval lines), loss.png, checkpoints/, metrics.json
and, at the end, model/ (a checkpoint the qwen_vl planner loads).

Exit codes as ``step-run``: 0 done, 2 a user error (bad recipe, override or data; the key is
named), 130 interrupted or stopped by ``--stop-after`` (``--resume`` continues).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Sequence
from typing import TextIO

from step_framework.cli import EXIT_INTERRUPTED, EXIT_OK, CommandParser, add_recipe_arguments, run_command
from step_framework.errors import UserError
from step_framework.recipe import LoadedRecipe
from step_framework.registry import StageSpec
from step_framework.stages import BuildContext
from step_framework.training import TrainRequest


def _parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="step-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                     allow_abbrev=False)
    add_recipe_arguments(parser, recipe_help="training recipe YAML file", episodes=False,
                         resume_help="continue from the run folder's newest checkpoint")
    parser.add_argument("--stop-after", type=int, default=None, metavar="N",
                        help="stop after optimiser step N with a checkpoint, as a preempted job (then --resume)")
    return parser


def trainer_of(recipe: str, overrides: Sequence[str] = ()) -> str:
    """The recipe's ``trainer`` after its ``extends:`` parents and ``overrides`` (``vlm`` when it
    names none); an unreadable file is left to the loader."""
    from step_framework.recipe import merged_data

    try:
        return str(merged_data(recipe, overrides).get("trainer", "vlm"))
    except UserError:
        return "vlm"


def load(recipe: str, overrides: Sequence[str]) -> tuple[StageSpec, LoadedRecipe]:
    """(the trainer's registry entry, the recipe validated against its schema); the recipe's
    ``plugins:`` are imported (one may add a backbone or a trainer's helpers)."""
    from step_framework.plugins import load_plugins
    from step_framework.recipe import load_recipe

    plugins = load_plugins()
    spec = plugins.stages.get("trainer", trainer_of(recipe, overrides), where=f"{recipe}: trainer: ")
    loaded = load_recipe(recipe, overrides, model=spec.params)  # type: ignore[arg-type]
    if loaded.plugin_modules:
        load_plugins(loaded.plugin_modules)
    return spec, loaded


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``step-train``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out = out or sys.stdout
    err = err or sys.stderr
    try:
        return run_command(lambda: _run(argv, out, err), err,
                           interrupted="interrupted: the newest checkpoint is kept; continue with --resume")
    finally:
        _close_processes()


def _run(argv: list[str], out: TextIO, err: TextIO) -> int:
    if not argv:
        raise UserError("no recipe given", hint="step-train RECIPE.yaml [KEY.PATH=VALUE ...]; see --help")
    args = _parser().parse_intermixed_args(argv)
    spec, loaded = load(args.recipe, args.overrides)
    if args.print_recipe:
        out.write(loaded.to_yaml())
        return EXIT_OK
    if args.stop_after is not None and args.stop_after < 1:
        raise UserError(f"--stop-after {args.stop_after}: expected a step number ≥ 1")
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s")
    recipe = loaded.recipe
    trainer = spec.build(recipe, BuildContext(seed=recipe.seed, recipe_name=recipe.name))
    outcome = trainer.train(TrainRequest(loaded, resume=args.resume, overwrite=args.overwrite,
                                         stop_after=args.stop_after, show_progress=not args.quiet,
                                         argv=("step-train", *argv)))
    if os.environ.get("RANK", "0") != "0":
        return EXIT_INTERRUPTED if outcome.interrupted else EXIT_OK
    (err if outcome.interrupted else out).write("".join(line + "\n" for line in outcome.summary))
    return EXIT_INTERRUPTED if outcome.interrupted else EXIT_OK


def _close_processes() -> None:
    try:
        import torch.distributed as dist
    except ImportError:
        return
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


if __name__ == "__main__":
    sys.exit(main())
