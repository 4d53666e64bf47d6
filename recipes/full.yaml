# The full STEP pipeline with the embedded defaults: runs on a fresh machine with no download.
# The point-level planner is STEP-lite, learned here from our own STEP-CoT data (train layouts
# only: six DAgger rounds, recipes/chains/step-lite.yaml); its weights ship in
# plugins/lite/weights/ and are checked by hash (docs/step-lite.md). The decoding rules were
# chosen on valid_unseen: no opening of a container it opened (remember_openings), not the object
# it put down (fetch_another), ObjectNav's stop only with the target in view within 1 m
# (final_stop_m). recipes/heuristic.yaml is the same pipeline with the hand-written planner.
#   step-run recipes/full.yaml                 (24 valid_unseen episodes, 3 per task type: a quick
#                                               look on a development split)
#   step-run recipes/full.yaml run.episodes=40 (the whole valid_unseen split, 5 per task type)
# Numbers to quote come from the test splits (tune on train/valid only, report on test):
#   step-run recipes/full.yaml environment.params.split=test_unseen run.episodes=null run.workers=2
# Oracle setting: the gt segmenter (ground-truth segmentation); recipe.yaml and metrics.json list it.
name: full
seed: 0
description: >
  SAPIEN (valid_unseen by default) with oracle segmentation, Set-of-Mark markers, voxel semantic map,
  Annotated Semantic Map, rule-based task breakdown, the STEP-lite learned planner and FMM.
environment: {type: sapien, params: {split: valid_unseen}}
segmenter: {type: gt}
marker_prompter: {type: som}
mapper: {type: voxel}
map_renderer: {type: asm}
task_decomposer: {type: rules}
local_planner: {type: fmm}
planner:
  type: step_lite
  params: {remember_openings: true, fetch_another: true, final_stop_m: 1.0}
run: {episodes: 24, max_steps: 1000, max_failed_actions: 10, max_local_steps: 40, workers: 1, record: false}
