"""``step-model``: build STEP checkpoints.

    step-model init --base <Qwen2.5-VL folder or hub id> --out <folder>

``init`` adds the map stream (a copy of the vision tower and its merger), the boundary tokens
s_inst / s_map / s_view and the STEP chat template to a base Qwen2.5-VL checkpoint and writes a
STEP checkpoint that the ``qwen_vl`` planner and the trainer load. Exit codes: 0 done, 2 a user
error (bad arguments, a base that is missing or not Qwen2.5-VL, an output folder that is not empty).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from step_framework.cli import EXIT_OK, CommandParser, run_command

from .checkpoint import init_step_checkpoint


def _parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="step-model", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                     allow_abbrev=False)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=CommandParser)
    init = commands.add_parser("init", help="build a STEP checkpoint from a Qwen2.5-VL checkpoint")
    init.add_argument("--base", required=True, help="the Qwen2.5-VL checkpoint: a folder or a hub id")
    init.add_argument("--out", required=True, type=Path, help="the new STEP checkpoint folder (new or empty)")
    init.add_argument("--online", action="store_true", help="allow downloading a hub id (default: offline only)")
    return parser


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``step-model``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out = out or sys.stdout

    def body() -> int:
        args = _parser().parse_args(argv)
        path = init_step_checkpoint(args.base, args.out, local_files_only=not args.online)
        out.write(f"wrote STEP checkpoint {path}\n")
        return EXIT_OK

    return run_command(body, err or sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
