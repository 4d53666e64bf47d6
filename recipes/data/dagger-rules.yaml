# On-policy STEP-CoT rounds on the subgoals the learner is evaluated with: recipes/data/dagger.yaml
# with the rules task decomposer of recipes/full.yaml instead of the oracle. The episode's own
# (ground-truth) subgoals spell out where a hidden object is ("navigate Fridge, open Fridge,
# pickup DishSponge"); the instruction's do not ("navigate DishSponge, pickup DishSponge"), so
# only these rounds show the learner a search for an object inside a closed container, labelled by
# the search teacher until the object is in view, then by the expert for the decomposer's subgoal
# (the environment aligns each parsed subgoal with an instance: plugins/sapien_env/alignment.py).
#   step-data recipes/data/dagger-rules.yaml data.onpolicy.round=4 run.out_dir=data/dagger600 \
#     environment.params.episodes=600 planner.params.weights=runs/train/<model>/model.safetensors
extends: dagger.yaml
name: dagger-rules
description: >
  On-policy rounds on SAPIEN train: STEP-lite (or the teacher, on DAgger's schedule) drives with the
  perception stack and the rules task decomposer of recipes/full.yaml; the teacher labels every
  decision visited, for the parsed subgoal it was taken for.
task_decomposer: {type: rules}
