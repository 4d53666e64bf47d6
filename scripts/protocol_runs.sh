#!/usr/bin/env bash
# The evaluation protocol's runs: every recipe on test_unseen and test_seen, all episodes, 2 workers.
#   bash scripts/protocol_runs.sh [out_dir]      (resumable: finished runs are skipped by --resume)
# Then: .venv/bin/python scripts/results_table.py runs/protocol/*/
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-runs/protocol}
run() {  # recipe split
    .venv/bin/step-run "recipes/$1.yaml" "environment.params.split=$2" run.episodes=null run.workers=2 \
        "run.out_dir=$out/$1-$2" --resume
}
for split in test_unseen test_seen; do run full "$split"; run expert "$split"; done
for recipe in oracle-goal noisy-seg rgb-only no-map; do
    for split in test_unseen test_seen; do run "$recipe" "$split"; done
done
