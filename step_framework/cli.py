"""``step-run``: run a recipe, print the resolved recipe, or list the installed plugins.

Exit codes: 0 done, 1 an episode failed under ``--fail-fast`` or the run was aborted, 2 a user error (bad recipe,
unknown stage, bad override) or a stop the user must clear before going on (another process writes the run
folder: :class:`~step_framework.folder_lock.FolderBusy`; the disk is full: :class:`~step_framework.disk.DiskFull`,
what was written is kept, ``--resume`` when there is room), 130 interrupted (what was written is kept; ``--resume``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn, TextIO

from .errors import RunAborted, UserError, show_stage_api_deprecations

EXIT_OK, EXIT_EPISODE_FAILED, EXIT_USER_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130

DESCRIPTION = """\
Run a STEP recipe: step-run RECIPE.yaml [KEY.PATH=VALUE ...]

  step-run recipes/full.yaml
  step-run recipes/full.yaml planner.type=expert run.episodes=5 run.out_dir=runs/try
  step-run recipes/full.yaml --print-recipe
  step-run recipes/full.yaml run.workers=8 --backend ray [--address HOST:6379]
  step-run plugins              list installed plugins and the stages they provide
"""


class CommandParser(argparse.ArgumentParser):
    """argparse for every ``step-*`` command: a usage mistake is a :class:`UserError` (exit 2, no
    traceback) whose hint names the command's ``--help``."""

    def error(self, message: str) -> NoReturn:
        raise UserError(message, hint=f"see {self.prog} --help")


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--backend`` and ``--address``: shorthands for the recipe's ``run.backend`` and ``run.address``."""
    parser.add_argument("--backend", metavar="{local,ray}",
                        help="where episodes run (run.backend): local processes (default) or Ray tasks")
    parser.add_argument("--address", help="Ray cluster to join (run.address); unset: start a local Ray instance")


def add_recipe_arguments(
    parser: argparse.ArgumentParser,
    *,
    recipe_help: str = "recipe YAML file",
    resume_help: str = "continue a run folder, skipping finished episodes",
    overwrite_help: str = "start an existing run folder again",
    episodes: bool = True,
) -> None:
    """The arguments of every command that runs a recipe (``step-run``, ``step-data``,
    ``step-train``): the recipe, its overrides, ``--print-recipe``, ``--resume``/``--overwrite``
    of its folder and ``-q``; with ``episodes`` also ``--fail-fast``, ``--backend``/``--address``
    (:func:`add_executor_arguments`) and ``-p`` (extra plugin modules)."""
    parser.add_argument("recipe", help=recipe_help)
    parser.add_argument("overrides", nargs="*", metavar="KEY.PATH=VALUE", help="override recipe values (YAML)")
    parser.add_argument("--print-recipe", action="store_true", help="print the resolved recipe and exit")
    folder = parser.add_mutually_exclusive_group()
    folder.add_argument("--resume", action="store_true", help=resume_help)
    folder.add_argument("--overwrite", action="store_true", help=overwrite_help)
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    if not episodes:
        return
    parser.add_argument("--fail-fast", action="store_true", help="stop at the first episode that raises")
    add_executor_arguments(parser)
    parser.add_argument(
        "-p", dest="plugins", action="append", default=[], metavar="MODULE", help="load an extra plugin module"
    )


def executor_overrides(args: argparse.Namespace) -> list[str]:
    """``--backend``/``--address`` as overrides, to apply after the command line's own."""
    given = {"run.backend": args.backend, "run.address": args.address}
    return [f"{key}={json.dumps(value)}" for key, value in given.items() if value is not None]


def run_command(body: Callable[[], int], err: TextIO, interrupted: str = "interrupted") -> int:
    """Run a command's body and turn its failures into exit codes: a user error is printed with
    its hint (2), an aborted run (1), Ctrl-C (130, printing ``interrupted``). A stage that uses a
    deprecated form of the stage API is shown once per place (Python hides DeprecationWarnings
    raised outside ``__main__``)."""
    show_stage_api_deprecations()
    try:
        return body()
    except UserError as exc:
        err.write(f"error: {exc.message}\n")
        if exc.hint:
            err.write(f"  hint: {exc.hint}\n")
        return EXIT_USER_ERROR
    except RunAborted as exc:
        err.write(f"error: {exc}\n")
        return EXIT_EPISODE_FAILED
    except KeyboardInterrupt:
        err.write(f"{interrupted}\n")
        return EXIT_INTERRUPTED


def _parser() -> argparse.ArgumentParser:
    parser = CommandParser(
        prog="step-run",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        allow_abbrev=False,
    )
    add_recipe_arguments(parser, recipe_help="recipe YAML file, or 'plugins'")
    return parser


def _print_plugins(out: TextIO, extra: Sequence[str]) -> None:
    from .kinds import CORE
    from .plugins import load_plugins

    plugins = load_plugins(extra)
    by_plugin: dict[str, list[str]] = {}
    for spec in plugins.stages:
        by_plugin.setdefault(spec.plugin, []).append(f"{spec.kind} {spec.name}")
    out.write("plugins:\n")
    for info in plugins.infos:
        origin = f"{info.distribution} {info.version}".strip() or "local"
        out.write(f"  {info.name} ({origin}) {info.module}\n")
        for stage in by_plugin.get(info.name, []):
            out.write(f"      {stage}\n")
    out.write("stages by kind (the episode loop's kinds, then those plugins declare):\n")
    for kind in plugins.stages.kinds:
        specs = [s for s in plugins.stages if s.kind == kind.name]
        declared = "" if kind.plugin == CORE else f"  [declared by {kind.plugin}: {kind.summary}]"
        out.write(f"  {kind.name}: {', '.join(s.name for s in specs) or '(none installed)'}{declared}\n")
        for spec in specs:
            if spec.summary:
                out.write(f"      {spec.name}: {spec.summary}\n")


def _pct(value: Any) -> str:
    return f"{100 * float(value):6.2f}" if isinstance(value, (int, float)) else "     -"


def _sr_with_interval(m: dict[str, Any]) -> str:
    """``SR [lo, hi]`` in percent, e.g. `` 70.8 [50.8, 85.1]`` (the Wilson 95 % interval)."""
    sr, interval = m.get("sr"), m.get("sr_ci95")
    text = f"{100 * float(sr):5.1f}" if isinstance(sr, (int, float)) else "    -"
    if isinstance(interval, (list, tuple)) and len(interval) == 2:
        lo, hi = (100 * float(v) for v in interval)
        return f"{text} [{lo:5.1f}, {hi:5.1f}]"
    return f"{text:20}"


def format_metrics(metrics: dict[str, Any]) -> str:
    """A small table of the headline figures, overall and per task type.

    SR comes with its Wilson 95 % interval; SPL shows ``-`` where it does not apply (runs or task
    types without navigation episodes). The last line names the oracle settings the run used."""
    header = (f"{'':38} {'n':>4} {'SR% [95% CI]':>20} {'GC%':>6} {'PLW-SR':>6} {'PLW-GC':>6} {'SPL%':>6} "
              f"{'calls':>6} {'steps':>6}")
    rows = [header]

    def row(name: str, m: dict[str, Any]) -> str:
        return (
            f"{name:38} {m.get('episodes', 0):>4} {_sr_with_interval(m)} {_pct(m.get('gc'))} "
            f"{_pct(m.get('plw_sr'))} {_pct(m.get('plw_gc'))} {_pct(m.get('spl'))} "
            f"{m.get('planner_calls_mean', 0):6.1f} {m.get('steps_mean', 0):6.1f}"
        )

    rows.append(row("all", metrics))
    for task_type, m in metrics.get("by_task_type", {}).items():
        rows.append(row(f"  {task_type}", m))
    rows.append("oracle settings: " + (", ".join(metrics.get("oracle") or []) or "none"))
    return "\n".join(rows)


def format_timing(metrics: dict[str, Any]) -> str:
    """Where the episodes' time went: the summed episode time, the environment's share of it
    (its reset and steps with their pictures) and the rest over the environment, the
    ``loop_overhead`` of ``benchmarks/episode.py``; empty for a run without the figures."""
    total, environment = metrics.get("duration_s"), metrics.get("environment_s")
    if not isinstance(total, (int, float)) or not isinstance(environment, (int, float)) or environment <= 0:
        return ""
    return (f"time: episodes {total:.1f} s, the environment {environment:.1f} s ({100 * environment / total:.0f} %), "
            f"the rest over the environment {(total - environment) / environment:.3f}")


def _run(args: argparse.Namespace, argv: Sequence[str], out: TextIO, err: TextIO) -> int:
    from .runner import prepare, run_recipe

    plugins, loaded = prepare(args.recipe, [*args.overrides, *executor_overrides(args)], args.plugins)
    if args.print_recipe:
        out.write(loaded.to_yaml())
        return EXIT_OK
    outcome = run_recipe(
        plugins,
        loaded,
        resume=args.resume,
        overwrite=args.overwrite,
        fail_fast=args.fail_fast,
        show_progress=not args.quiet,
        argv=["step-run", *argv],
    )
    out.write(format_metrics(outcome.metrics) + "\n")
    timing = format_timing(outcome.metrics)
    if timing:
        out.write(timing + "\n")
    errors = outcome.metrics.get("errors", 0)
    out.write(f"run folder: {outcome.run_dir}  (errors: {errors})\n")
    if outcome.failed_fast is not None:
        err.write(f"episode {outcome.failed_fast.episode_id} raised (--fail-fast):\n{outcome.failed_fast.error}")
        return EXIT_EPISODE_FAILED
    if outcome.interrupted:
        err.write(f"interrupted: finished episodes are kept in {outcome.run_dir}; continue with --resume\n")
        return EXIT_INTERRUPTED
    return EXIT_OK


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``step-run``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out = out or sys.stdout
    err = err or sys.stderr

    def body() -> int:
        if not argv:
            raise UserError("no recipe given", hint="step-run RECIPE.yaml [KEY.PATH=VALUE ...]; see step-run --help")
        args = _parser().parse_intermixed_args(argv)
        if args.recipe == "plugins":
            if args.overrides:
                raise UserError("step-run plugins takes no further arguments")
            _print_plugins(out, args.plugins)
            return EXIT_OK
        return _run(args, argv, out, err)

    return run_command(body, err)
