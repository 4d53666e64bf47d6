# STEP-lite's SR with the avoid_failed decoding rule on and off (issue 24: once the model reads
# its failures, is the rule still needed?). Give the weights to compare on the command line:
#   step-sweep recipes/sweeps/lite-avoid-failed.yaml                           (the shipped weights, valid_unseen)
#   step-sweep recipes/sweeps/lite-avoid-failed.yaml planner.params.weights=runs/train/step-lite-search/model.safetensors
#   step-sweep recipes/sweeps/lite-avoid-failed.yaml run.episodes=24 --resume
#   step-report runs/sweeps/lite-avoid-failed
name: lite-avoid-failed
description: STEP-lite with and without avoid_failed, valid_unseen (choose defaults here, never on a test split)
splits: [valid_unseen]
overrides: [run.workers=2, run.episodes=null]
cells:
  - {name: avoid-failed, recipe: ../full.yaml, overrides: [planner.params.avoid_failed=true]}
  - {name: no-avoid-failed, recipe: ../full.yaml, overrides: [planner.params.avoid_failed=false]}
