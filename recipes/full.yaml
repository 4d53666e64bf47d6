# The full STEP pipeline with the embedded defaults: no model weights, runs on a fresh machine.
#   step-run recipes/full.yaml                 (24 valid_unseen episodes, 3 per task type: about 3 minutes on
#                                               2 CPU cores: a quick look on a development split)
#   step-run recipes/full.yaml run.episodes=40 (the whole valid_unseen split, 5 per task type)
# Numbers to quote come from the test splits (tune on train/valid only, report on test):
#   step-run recipes/full.yaml environment.params.split=test_unseen run.episodes=null run.workers=2
# Oracle setting: the gt segmenter (ground-truth segmentation); recipe.yaml and metrics.json list it.
name: full
seed: 0
description: >
  SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark markers, voxel semantic map,
  Annotated Semantic Map, rule-based task breakdown, the heuristic point-level planner and FMM.
environment: {type: sapien, params: {split: valid_unseen}}
segmenter: {type: gt}
marker_prompter: {type: som}
mapper: {type: voxel}
map_renderer: {type: asm}
task_decomposer: {type: rules}
local_planner: {type: fmm}
planner: {type: heuristic}
run: {episodes: 24, max_steps: 1000, max_failed_actions: 10, max_local_steps: 40, workers: 1, record: false}
