"""How fast the STEP-CoT data engine makes kept samples (Streams A and B together).

Runs ``step-data`` on a few episodes (default: the first 12 of ``train`` with 2 workers and the
recipe's template teacher) into a temporary folder, then prints

    datagen median_ms=<per kept sample, per worker> samples_per_s=<kept samples / wall time of the
    episodes> command_samples_per_s=<kept / wall time of the whole command, start-up included>
    stream_a_pass=<share of Stream A candidates kept> samples=<n> episodes=<n> workers=<n>

``median_ms`` is the median over episodes of (episode time / kept samples of that episode).
``samples_per_s`` spans the first episode's start to the last episode's end (run log), so
worker start-up (SAPIEN's render context) is excluded; ``command_samples_per_s`` includes it.

    .venv/bin/python benchmarks/data.py [--episodes 12] [--workers 2] [key=value ...]
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

from step_plugins.data import cli
from step_plugins.data.records import read_manifest

ROOT = Path(__file__).resolve().parent.parent


def _episodes_span_s(log: Path, first_duration_s: float) -> float:
    """Seconds from the first episode's start to the last episode's end, from ``run.log``'s
    episode lines (the first episode started its own duration before its line)."""
    stamps = [datetime.strptime(line[:23], "%Y-%m-%d %H:%M:%S,%f")
              for line in log.read_text(encoding="utf-8").splitlines() if " INFO episode " in line]
    return (stamps[-1] - stamps[0]).total_seconds() + first_duration_s


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--recipe", default=str(ROOT / "recipes" / "data" / "stepcot.yaml"))
    parser.add_argument("--episodes", type=int, default=12)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("overrides", nargs="*", help="recipe overrides, e.g. environment.params.split=valid_seen")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "data"
        out, err = io.StringIO(), io.StringIO()
        started = time.perf_counter()
        code = cli.main([args.recipe, f"run.episodes={args.episodes}", f"run.workers={args.workers}",
                         f"run.out_dir={folder}", "-q", *args.overrides], out=out, err=err)
        command_s = time.perf_counter() - started
        if code != 0:
            sys.stderr.write(err.getvalue())
            return code
        manifest = read_manifest(folder)
        results = [json.loads(line) for line in (folder / "results.jsonl").read_text().splitlines()]
        per_sample = [1000.0 * r["duration_s"] / n for r in results
                      if (n := sum(r.get("extra", {}).get("data", {}).get("kept", {}).values()))]
        kept = sum(manifest["samples"].values())
        made_a = manifest["candidates"].get("A/action", 0)
        kept_a = made_a - sum(manifest["rejections"].values())
        span = _episodes_span_s(folder / "run.log", results[0]["duration_s"])
    print(
        f"datagen median_ms={statistics.median(per_sample):.1f} samples_per_s={kept / span:.1f} "
        f"command_samples_per_s={kept / command_s:.1f} stream_a_pass={kept_a / max(made_a, 1):.3f} "
        f"samples={kept} episodes={len(results)} workers={args.workers}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
