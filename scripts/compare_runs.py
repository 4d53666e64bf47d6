"""Compare run folders on the episodes they all finished (a fair side-by-side of partial runs).

    python scripts/compare_runs.py results/protocol/heuristic-test_unseen results/lite/*-test_unseen*

Prints a Markdown row per run: episodes, SR with its Wilson 95 % interval, GC, PLW-SR, SPL
(ObjectNav), planner calls and latency, computed by the framework's own ``summarize`` over the
episode ids common to every run given (``--all`` uses each run's own episodes instead).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from step_framework.metrics import summarize
from step_framework.run_folder import RunFolder


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders")
    parser.add_argument("--all", action="store_true", help="each run over its own finished episodes")
    args = parser.parse_args()
    finished = {run: RunFolder(run).finished() for run in args.runs}
    common = set.intersection(*(set(done) for done in finished.values()))
    sys.stdout.write("| run | episodes | SR [95 % CI] | GC | PLW-SR | SPL | calls | latency ms |\n|---|---|---|---|---|---|---|---|\n")
    for run, done in finished.items():
        results = [r for i, r in sorted(done.items()) if args.all or i in common]
        m = summarize(results)
        lo, hi = m["sr_ci95"] or (0.0, 0.0)
        sys.stdout.write(f"| {run.name} | {m['episodes']} | {_pct(m['sr'])} [{_pct(lo)}, {_pct(hi)}] | {_pct(m['gc'])} "
                         f"| {_pct(m['plw_sr'])} | {_pct(m['spl'])} | {m['planner_calls_mean']:.1f} "
                         f"| {m['planner_latency_ms_mean']:.1f} |\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
