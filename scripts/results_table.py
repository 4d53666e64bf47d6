"""Print the ablation-ladder table (Tab. 3) of run folders as Markdown: a thin front of ``step-report``.

    python scripts/results_table.py results/protocol/*/

One row per recipe and split (its ``metrics.json`` and ``recipe.yaml``): seeds, episodes, SR with its
Wilson 95 % interval, GC, PLW-SR, PLW-GC and the oracle settings the run used. ``step-report``
writes this table with the others (Tab. 2, 4, 5, failure modes), as Markdown, CSV and charts.
"""

from __future__ import annotations

import argparse
import sys

from step_framework.errors import UserError
from step_framework.report import group_runs, load_runs, tab3
from step_framework.report.output import markdown


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run folders (or folders of them)")
    args = parser.parse_args()
    try:
        runs = load_runs(args.runs)
    except UserError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    sys.stdout.write(markdown(tab3(group_runs(runs))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
