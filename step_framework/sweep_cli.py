"""``step-sweep``: run every cell of a sweep file, one ordinary run folder each.

    step-sweep recipes/sweeps/tab3.yaml [KEY.PATH=VALUE ...] [--resume | --overwrite] [--dry-run]
               [--backend ray [--address HOST:6379]]

Overrides on the command line apply to every cell (e.g. ``run.episodes=24``). ``--resume`` skips
finished cells and continues the unfinished one; ``--dry-run`` validates every cell and lists
the run folders. With ``--backend ray`` every cell runs on one Ray session, so Ray's worker
processes keep their simulators from cell to cell. Exit codes as ``step-run``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, TextIO

from .cli import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    CommandParser,
    _sr_with_interval,
    add_executor_arguments,
    executor_overrides,
    run_command,
)
from .errors import UserError
from .folder_lock import FolderLock
from .progress import clock
from .sweep import SWEEP_FILE, PlannedRun, Sweep, is_complete, load_sweep, write_plan

if TYPE_CHECKING:
    from .plugins import Plugins
    from .recipe import LoadedRecipe


def _parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="step-sweep", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                     allow_abbrev=False)
    parser.add_argument("sweep", help="sweep YAML file")
    parser.add_argument("overrides", nargs="*", metavar="KEY.PATH=VALUE", help="overrides for every cell")
    folder = parser.add_mutually_exclusive_group()
    folder.add_argument("--resume", action="store_true", help="skip finished cells, continue the unfinished one")
    folder.add_argument("--overwrite", action="store_true", help="start every cell again")
    parser.add_argument("--dry-run", action="store_true", help="validate every cell and list the run folders")
    parser.add_argument("-q", "--quiet", action="store_true", help="no per-episode progress display")
    add_executor_arguments(parser)
    return parser


def sweep(argv: Sequence[str], out: TextIO, err: TextIO) -> int:
    from .runner import prepare

    args = _parser().parse_intermixed_args(argv)
    spec, runs = load_sweep(args.sweep, [*args.overrides, *executor_overrides(args)])
    prepared = [(run, *prepare(run.recipe, run.overrides)) for run in runs]  # every cell validated first
    out_dir = runs[0].run_dir.parent
    if args.dry_run:
        for run, _, loaded in prepared:
            out.write(f"{run.run_dir}  ({loaded.recipe.name}, oracle: {', '.join(loaded.recipe.oracle) or 'none'})\n")
        return EXIT_OK
    with FolderLock(out_dir, setting="out_dir", command="step-sweep"):  # one sweep at a time in its folder
        return _run_cells(args, argv, spec, runs, prepared, out, err)


def _run_cells(args: argparse.Namespace, argv: Sequence[str], spec: Sweep, runs: list[PlannedRun],
               prepared: list[tuple[PlannedRun, Plugins, LoadedRecipe]], out: TextIO, err: TextIO) -> int:
    from .runner import executor_session, run_recipe

    out_dir = runs[0].run_dir.parent
    if (out_dir / SWEEP_FILE).exists() and not (args.resume or args.overwrite):
        raise UserError(f"sweep folder {out_dir} already holds a sweep",
                        hint="continue it with --resume, or start again with --overwrite")
    with executor_session([loaded.recipe for _, _, loaded in prepared]):  # one Ray session for every cell
        write_plan(spec, runs, out_dir)
        started = time.monotonic()
        episodes_done, cells_timed, time_spent = 0, 0, 0.0
        for index, (run, plugins, loaded) in enumerate(prepared, 1):
            header = f"[cell {index}/{len(runs)}] {run.label}"
            if args.resume and is_complete(run.run_dir):
                out.write(f"{header}: complete, skipped\n")
                continue
            cell_started = time.monotonic()
            out.write(f"{header}: {loaded.recipe.name} -> {run.run_dir}\n")
            out.flush()
            outcome = run_recipe(plugins, loaded, resume=args.resume and run.run_dir.exists(),
                                 overwrite=args.overwrite, show_progress=not args.quiet, argv=["step-sweep", *argv])
            spent = time.monotonic() - cell_started
            episodes_done += len(outcome.results)
            cells_timed += 1
            time_spent += spent
            left = len(runs) - index
            eta = f", ETA {clock(time_spent / cells_timed * left)}" if left else ""
            out.write(f"{header}: SR {_sr_with_interval(outcome.metrics).strip()} over {len(outcome.results)} episodes "
                      f"in {clock(spent)}; sweep: {index}/{len(runs)} cells, {episodes_done} episodes, "
                      f"elapsed {clock(time.monotonic() - started)}{eta}\n")
            out.flush()
            if outcome.interrupted:
                err.write(f"interrupted in {run.run_dir}: continue the sweep with --resume\n")
                return EXIT_INTERRUPTED
    out.write(f"sweep folder: {out_dir}  (step-report {out_dir})\n")
    return EXIT_OK


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``step-sweep``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out = out or sys.stdout
    err = err or sys.stderr

    def body() -> int:
        if not argv:
            raise UserError("no sweep file given", hint="step-sweep SWEEP.yaml [KEY.PATH=VALUE ...]")
        return sweep(argv, out, err)

    return run_command(body, err)
