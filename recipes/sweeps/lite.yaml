# STEP-lite against the heuristic planner, and STEP-lite's ablations (Tab. 3 style): each
# ablation is trained with recipes/train/step-lite.yaml minus one input or one kind of data
# (the commands are in that file's header), then run with recipes/full.yaml.
# These are the first weights' ablations; the learned ladder of the shipped recipe is lite-ladder.yaml.
#   step-sweep recipes/sweeps/lite.yaml                      (test_unseen, all 200 episodes)
#   step-sweep recipes/sweeps/lite.yaml run.episodes=40 --resume
#   step-report runs/sweeps/lite
name: lite
description: STEP-lite (learned) versus heuristic, and STEP-lite ablations, on test_unseen
splits: [test_unseen]
overrides: [run.workers=2, run.episodes=null]
cells:
  - {name: heuristic, recipe: ../heuristic.yaml}
  - {name: step-lite, recipe: ../full.yaml}
  - {name: no-map, recipe: ../full.yaml, overrides: [planner.params.weights=runs/train/lite-no-map/model.safetensors]}
  - {name: no-markers, recipe: ../full.yaml, overrides: [planner.params.weights=runs/train/lite-no-markers/model.safetensors]}
  - {name: no-cot, recipe: ../full.yaml, overrides: [planner.params.weights=runs/train/lite-no-cot/model.safetensors]}
  - {name: no-stream-b, recipe: ../full.yaml, overrides: [planner.params.weights=runs/train/lite-no-stream-b/model.safetensors]}
