"""Print a Markdown table of run folders' headline metrics, with SR intervals and oracle settings.

    python scripts/results_table.py results/protocol/*/

One row per run folder (its ``metrics.json`` and ``recipe.yaml``): episodes, SR with its Wilson
95 % interval, GC, PLW-SR, PLW-GC, SPL (ObjectNav only), and the oracle settings the run used.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml


def _pct(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:.1f}"


def row(folder: Path) -> str:
    metrics = json.loads((folder / "metrics.json").read_text())
    recipe = yaml.safe_load((folder / "recipe.yaml").read_text())
    split = recipe["environment"].get("params", {}).get("split", "?")
    lo, hi = metrics.get("sr_ci95") or (None, None)
    interval = f" [{_pct(lo)}, {_pct(hi)}]" if lo is not None else ""
    oracle = ", ".join(metrics.get("oracle") or recipe.get("oracle") or []) or "none"
    episodes = str(metrics["episodes"])
    if not metrics.get("complete", True):  # an interrupted run: say how far it got
        episodes += f" of {metrics.get('episodes_in_split', '?')} (unfinished)"
    return (
        f"| `{recipe['name']}` | {split} | {episodes} | {_pct(metrics['sr'])}{interval} | "
        f"{_pct(metrics['gc'])} | {_pct(metrics['plw_sr'])} | {_pct(metrics['plw_gc'])} | "
        f"{_pct(metrics.get('spl'))} | {oracle} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders")
    args = parser.parse_args()
    print("| recipe | split | episodes | SR [95 % CI] | GC | PLW-SR | PLW-GC | SPL (ObjectNav) | oracle |")
    print("|---|---|---|---|---|---|---|---|---|")
    for folder in args.runs:
        print(row(folder))


if __name__ == "__main__":
    main()
