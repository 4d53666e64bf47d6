# recipes/full.yaml with the hand-written heuristic point-level planner instead of the learned
# STEP-lite: what full.yaml ran until 2026-12-25, and the baseline STEP-lite is measured against
# (docs/step-lite.md). Every other stage is full.yaml's. No model weights.
#   step-run recipes/heuristic.yaml                 (24 valid_unseen episodes, 3 per task type)
#   step-run recipes/heuristic.yaml run.episodes=40 (the whole valid_unseen split, 5 per task type)
# Numbers to quote come from the test splits (tune on train/valid only, report on test):
#   step-run recipes/heuristic.yaml environment.params.split=test_unseen run.episodes=null run.workers=2
# Oracle setting: the gt segmenter (ground-truth segmentation); recipe.yaml and metrics.json list it.
extends: full.yaml
name: heuristic
description: >
  SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark markers, voxel semantic map,
  Annotated Semantic Map, rule-based task breakdown, the heuristic point-level planner and FMM.
planner: {type: heuristic}
