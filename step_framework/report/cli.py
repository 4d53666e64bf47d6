"""``step-report RUN_OR_SWEEP ... [--out DIR] [--rooms FILE]``: the paper's tables from run folders.

Exit codes: 0 written, 2 a user error (no run folder found, a folder without metrics.json, an
unreadable rooms file), as ``step-run``'s.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from ..cli import EXIT_OK, CommandParser, run_command
from ..errors import UserError

DESCRIPTION = """\
Make the paper's tables (Tab. 2-5) and the failure-mode chart (Fig. 5) from run folders.

  step-report results/protocol                    a folder of run folders (a sweep)
  step-report runs/full-test_seen runs/full-test_unseen --out report/
  step-report 'runs/*-test_*' --rooms rooms.jsonl

Writes report.md, tab2.csv ... tab5.csv, failures.csv, failure_episodes.csv, and ladder/failures
charts (PNG and SVG) into --out (default: report/ beside the run folders).
"""


def _parser() -> argparse.ArgumentParser:
    parser = CommandParser(prog="step-report", description=DESCRIPTION,
                     formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False)
    parser.add_argument("runs", nargs="+", help="run folders, folders of run folders, or globs")
    parser.add_argument("--out", type=Path, help="where to write the report (default: report/ beside the runs)")
    parser.add_argument("--rooms", type=Path, action="append", default=[], metavar="FILE",
                        help="JSON lines naming ObjectNav target rooms for runs whose results lack them: "
                             "{episode_id, target_room} or episode records with info.target_room")
    return parser


def read_rooms(paths: Sequence[Path]) -> dict[str, str]:
    """Episode id -> target room type from JSON-lines files (see ``--rooms``)."""
    rooms: dict[str, str] = {}
    for path in paths:
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except OSError as exc:
            raise UserError(f"{path}: cannot read the rooms file ({exc.strerror or exc})") from None
        for number, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                data = json.loads(line)
                room = data.get("target_room") or (data.get("info") or {}).get("target_room")
                episode_id = str(data["episode_id"])
            except (ValueError, KeyError, AttributeError, TypeError):
                raise UserError(f"{path}:{number}: not a JSON object with episode_id",
                                hint="one {\"episode_id\": ..., \"target_room\": ...} per line") from None
            if room:
                rooms[episode_id] = str(room)
    return rooms


def default_out(folders: Sequence[Path]) -> Path:
    """``report/`` in the folder the run folders share, else in the current folder."""
    try:
        common = Path(os.path.commonpath([str(f.parent) for f in folders]))
    except ValueError:
        return Path.cwd() / "report"
    return common / "report" if str(common) not in ("", os.sep) else Path.cwd() / "report"


def main(argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Entry point of ``step-report``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    return run_command(lambda: _report(argv, out or sys.stdout), err or sys.stderr)


def _report(argv: Sequence[str], out: TextIO) -> int:
    from .output import write_report
    from .runs import load_runs
    from .tables import all_tables, group_runs

    args = _parser().parse_args(argv)
    runs = load_runs(args.runs)
    rooms = read_rooms(args.rooms)
    target = args.out or default_out([r.path for r in runs])
    tables = all_tables(runs, rooms)
    try:
        written = write_report(tables, group_runs(runs), target, [r.path for r in runs])
    except OSError as exc:
        raise UserError(f"cannot write the report into {target}: {exc.strerror or exc}",
                        hint="choose a writable folder with --out") from None
    out.write(f"{len(runs)} runs -> {target}\n")
    for path in written:
        out.write(f"  {path.name}\n")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
