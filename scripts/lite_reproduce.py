"""Retrain STEP-lite and check it against a reference run: by default the last step of the chain
behind the shipped weights (``dagger-s5``, recorded in ``results/lite/sight/train/dagger-s5/``),
within a stated tolerance.

Exact: sample counts, drops, parameter count, config. Within ``--tolerance`` points: the best
and the per-epoch held-out accuracy. Reported: the largest tensor difference and, when the
reference recorded fingerprints, whether the encoded data, the code and the threads match
(``step_plugins.lite.reproduce``). Exit 0 when it reproduces, 1 when it does not.

    bash scripts/setup.sh
    .venv/bin/python scripts/lite_chain.py                         # the rounds (data/sight600) and models, about 2 h 15 min
    .venv/bin/python scripts/lite_reproduce.py                     # ~15 min: trains the last model again, then compares
    .venv/bin/python scripts/lite_reproduce.py --skip-train        # compare a finished retrain again

Extra arguments are recipe overrides (``epochs=1``, ``data.dataset=...``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from step_plugins.learning import train_cli
from step_plugins.lite.reproduce import TOLERANCE_POINTS, compare
from step_plugins.lite.weights import SHIPPED

ROOT = Path(__file__).resolve().parents[1]
#: The record of the training that made the shipped file (recipes/chains/step-lite.yaml's last step).
REFERENCE = ROOT / "results" / "lite" / "sight" / "train" / "dagger-s5"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recipe", default=str(REFERENCE / "recipe.yaml"))
    parser.add_argument("--out", default="runs/train/step-lite-reproduce", help="the retrain's run folder")
    parser.add_argument("--reference-weights", default=str(SHIPPED))
    parser.add_argument("--reference-metrics", default=str(REFERENCE / "metrics.json"))
    parser.add_argument("--tolerance", type=float, default=TOLERANCE_POINTS, help="held-out accuracy, in points")
    parser.add_argument("--skip-train", action="store_true", help="compare the run already in --out")
    parser.add_argument("overrides", nargs="*", help="recipe overrides (key=value)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if not args.skip_train:
        code = train_cli.main([args.recipe, f"out_dir={out}", "export=null", "--overwrite", "-q", *args.overrides])
        if code != 0:
            return code
    result = compare(out / "metrics.json", out / "model.safetensors", Path(args.reference_metrics),
                     Path(args.reference_weights), args.tolerance)
    sys.stdout.write("\n".join(result.lines) + "\n")
    sys.stdout.write(("reproduced" if result.ok else f"NOT reproduced: {len(result.failures)} check(s) differ") + "\n")
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
