# STEP-CoT: expert trajectories on `train` -> validated chain-of-thought samples (Stream A) and
# primitive-skill questions (Stream B), with the full perception stack of recipes/full.yaml.
#   step-data recipes/data/stepcot.yaml                         (the default dataset, data/stepcot)
#   step-data recipes/data/stepcot.yaml run.episodes=10 run.out_dir=data/try
#   step-data recipes/data/stepcot.yaml environment.params.split=valid_unseen run.out_dir=data/stepcot-valid_unseen
#   step-data export data/stepcot --format qwen|llamafactory|parquet
#   step-data report data/stepcot
# Object Filtering (the map shows only the subgoal's entities): map_renderer.params.focus_only=true.
# docs/data.md explains every field, the labels and the teachers.
extends: ../full.yaml
name: stepcot
description: >
  The expert on SAPIEN train with oracle segmentation, Set-of-Mark markers, the voxel map and the
  Annotated Semantic Map; the template teacher, the rule judge and the five Stream B skills.
environment: {type: sapien, params: {split: train}}
task_decomposer: null
local_planner: null
planner: {type: expert}
run: {episodes: null, workers: 2, out_dir: data/stepcot}
data:
  keyframes: every
  lookahead: 8
  marker_tolerance_m: 0.3
  teacher: {type: template}
  judge: {type: rules}
  heldout_fraction: 0.2
