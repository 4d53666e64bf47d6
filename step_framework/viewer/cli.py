"""``step-view RUN_FOLDER [--out DIR]``: write a static HTML viewer of a run folder.

Exit codes: 0 written, 2 a user error (not a run folder, an unwritable output folder).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from ..cli import CommandParser
from ..errors import UserError

EXIT_OK, EXIT_USER_ERROR = 0, 2


def _parser() -> argparse.ArgumentParser:
    parser = CommandParser(
        prog="step-view",
        description="Write one static HTML page to browse a run folder's episodes and their recorded "
        "decisions (record them with run.record=true). Open the page from disk; no server needed.",
        allow_abbrev=False,
    )
    parser.add_argument("run_folder", type=Path, help="a folder step-run wrote (results.jsonl, recipe.yaml)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default RUN_FOLDER/viewer)")
    return parser


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``step-view``; returns the exit code."""
    from .load import load_run
    from .site import write_site

    out = out or sys.stdout
    err = err or sys.stderr
    try:
        args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
        run = load_run(args.run_folder)
        page = write_site(run, args.out if args.out is not None else args.run_folder / "viewer")
    except UserError as exc:
        err.write(f"error: {exc.message}\n")
        if exc.hint:
            err.write(f"  hint: {exc.hint}\n")
        return EXIT_USER_ERROR
    episodes = len(run["episodes"])
    out.write(f"wrote {page} ({episodes} episodes, {run['recorded_episodes']} recorded); open it in a browser:\n")
    out.write(f"  {page.resolve().as_uri()}\n")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
