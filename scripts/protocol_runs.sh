#!/usr/bin/env bash
# The evaluation protocol's runs: every recipe on test_unseen and test_seen, all episodes, 2 workers.
#   bash scripts/protocol_runs.sh [out_dir]      (resumable: finished episodes are skipped by --resume)
# Then: .venv/bin/python scripts/results_table.py results/protocol/*/
# Order: the default method (full: the learned STEP-lite planner), the heuristic planner and the
# expert's validity check on both splits, then each ablation (heuristic planner) on test_unseen,
# then on test_seen (the slowest, rgb-only, last). The heuristic-* folders of before 2026-12-25's
# switch were recorded as recipe `full` (full.yaml then ran the heuristic).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/protocol}
run() {  # recipe split; a finished run folder is kept as it is
    if .venv/bin/python -c 'import json, sys; sys.exit(0 if json.load(open(sys.argv[1])).get("complete") else 1)' \
        "$out/$1-$2/metrics.json" 2>/dev/null; then
        echo "$out/$1-$2: complete"; return
    fi
    .venv/bin/step-run "recipes/$1.yaml" "environment.params.split=$2" run.episodes=null run.workers=2 \
        "run.out_dir=$out/$1-$2" --resume
}
for split in test_unseen test_seen; do run full "$split"; done
for split in test_unseen test_seen; do run heuristic "$split"; done
for split in test_unseen test_seen; do run expert "$split"; done
for split in test_unseen test_seen; do
    for recipe in oracle-goal noisy-seg no-map rgb-only; do run "$recipe" "$split"; done
done
