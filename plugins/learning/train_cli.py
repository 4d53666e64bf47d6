"""``step-train``: fine-tune a Qwen2.5-VL (or STEP) checkpoint on STEP-CoT data from a recipe.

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


def _parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="step-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                     allow_abbrev=False)
    add_recipe_arguments(parser, recipe_help="training recipe YAML file", episodes=False,
                         resume_help="continue from the run folder's newest checkpoint")
    parser.add_argument("--stop-after", type=int, default=None, metavar="N",
                        help="stop after optimiser step N with a checkpoint, as a preempted job (then --resume)")
    return parser


def load(recipe: str, overrides: Sequence[str]):  # noqa: ANN201 (LoadedRecipe)
    from step_framework.recipe import load_recipe

    from .train_params import TrainRecipe

    return load_recipe(recipe, overrides, model=TrainRecipe)  # type: ignore[arg-type]


def trainer_of(recipe: str) -> str:
    """The recipe's ``trainer`` (``vlm`` unless it says ``step_lite``); an unreadable file is left to load()."""
    from pathlib import Path

    from step_framework.recipe import read_yaml

    try:
        return str(read_yaml(Path(recipe), "").get("trainer", "vlm"))
    except UserError:
        return "vlm"


def _train_lite(args: argparse.Namespace, argv: list[str], out: TextIO) -> int:
    from step_framework.recipe import load_recipe
    from step_plugins.lite.train import LiteTrainRecipe, train_lite

    loaded = load_recipe(args.recipe, args.overrides, model=LiteTrainRecipe)  # type: ignore[arg-type]
    if args.print_recipe:
        out.write(loaded.to_yaml())
        return EXIT_OK
    if args.resume or args.stop_after is not None:
        raise UserError("--resume and --stop-after are for the VLM trainer; a STEP-lite run takes minutes",
                        hint="run it again with --overwrite")
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s")
    outcome = train_lite(loaded.recipe, loaded.to_yaml(), ["step-train", *argv], show_progress=not args.quiet,
                         overwrite=args.overwrite)
    held = outcome.metrics["heldout"]
    out.write(f"trained {len(outcome.losses)} epochs: loss {outcome.losses[0]:.4f} -> {outcome.losses[-1]:.4f}; "
              f"held-out accuracy {held['accuracy']:.3f} (epoch {outcome.metrics['best_epoch']})\n")
    out.write(f"weights: {outcome.weights} (sha256 {outcome.sha256})\nrun folder: {outcome.run_dir}\n")
    return EXIT_OK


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
    if trainer_of(args.recipe) == "step_lite":
        return _train_lite(args, argv, out)
    loaded = load(args.recipe, args.overrides)
    if args.print_recipe:
        out.write(loaded.to_yaml())
        return EXIT_OK
    if args.stop_after is not None and args.stop_after < 1:
        raise UserError(f"--stop-after {args.stop_after}: expected a step number ≥ 1")
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s")
    from .trainer import train

    outcome = train(loaded, resume=args.resume, overwrite=args.overwrite, show_progress=not args.quiet,
                    argv=["step-train", *argv], stop_after=args.stop_after)
    if os.environ.get("RANK", "0") != "0":
        return EXIT_INTERRUPTED if outcome.interrupted else EXIT_OK
    if outcome.interrupted:
        err.write(f"stopped after step {outcome.steps_done}/{outcome.total_steps}; "
                  f"continue with --resume ({outcome.run_dir})\n")
        return EXIT_INTERRUPTED
    if outcome.losses:
        out.write(f"trained {outcome.total_steps} steps: loss {outcome.losses[0]:.4f} -> "
                  f"{outcome.losses[-1]:.4f}\n")
    out.write(f"run folder: {outcome.run_dir}\n")
    return EXIT_OK


def _close_processes() -> None:
    try:
        import torch.distributed as dist
    except ImportError:
        return
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


if __name__ == "__main__":
    sys.exit(main())
