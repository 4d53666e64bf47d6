# The privileged expert on the SAPIEN benchmark: exercises the environment end to end.
#   step-run recipes/expert.yaml                 (valid_unseen, 40 episodes; SR should be 1.0)
#   step-run recipes/expert.yaml environment.params.split=valid_seen
name: expert
seed: 0
description: >
  SAPIEN valid_unseen driven by the environment's ground-truth expert (shortest action sequences);
  no perception, mapping or decomposition stages.
environment: {type: sapien, params: {split: valid_unseen}}
segmenter: null
marker_prompter: null
mapper: null
map_renderer: null
task_decomposer: null
local_planner: null
planner: {type: expert}
run: {max_steps: 1000, max_failed_actions: 10, max_local_steps: 40, out_dir: runs/expert, workers: 1, record: false}
