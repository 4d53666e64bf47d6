# On-policy STEP-CoT (DAgger): in round n the learner (the recipe's planner) or the teacher drives,
# the teacher acting with probability beta_n = 0.75**n; every state visited is labelled by the
# teacher where it was visited (the expert's advice from that state once the target is in view or
# on the map, the weight-free heuristic's search while it is not), with the same Stream A sample,
# chain of thought and validation as recipes/data/stepcot.yaml. docs/data.md, "On-policy rounds".
#   step-data recipes/data/dagger.yaml                                   (round 1, shipped STEP-lite, -> data/dagger/round-01)
#   step-data recipes/data/dagger.yaml data.onpolicy.round=2 planner.params.weights=runs/train/dagger-1/model.safetensors
#   step-data recipes/data/dagger.yaml data.onpolicy.round=0             (beta 1: the teacher alone drives)
#   step-data recipes/data/dagger.yaml --resume                          (continue a stopped round)
# Each round is its own folder data/dagger/round-NN; after each round data/dagger/ holds the
# aggregate of every round in it (data/*.jsonl, manifest.json), the dataset a trainer reads.
extends: stepcot.yaml
name: dagger
description: >
  On-policy rounds on SAPIEN train: STEP-lite (or the teacher, on DAgger's schedule) drives with the
  perception stack of recipes/full.yaml and the episode's own subgoals; the teacher labels every
  decision visited, failed ones included.
task_decomposer: {type: oracle}
local_planner: {type: fmm}
planner: {type: step_lite}
run: {episodes: null, workers: 2, out_dir: data/dagger}
data:
  onpolicy:
    round: 1
    beta: {base: 0.75}
    mix: episode
    explorer: {type: heuristic, params: {navigate: false}}  # the search teacher
