# On-policy rounds for a learner with the navigate choice (STEP-lite's model.navigate): the rounds
# of recipes/data/dagger-rules.yaml with the search teacher allowed the heuristic's strongest
# search move, a walk to a category the map shows (a usual place of the object, a container),
# and its navigate decisions kept as labels. The heuristic without that move scores 10 points
# less on valid_unseen (docs/step-lite.md, "The teacher in the learner's action space").
# A navigate is outside the paper's action space (Eq. 8: markers in view and base actions).
#   step-data recipes/data/dagger-navigate.yaml data.onpolicy.round=6 data.onpolicy.mix=step \
#     run.out_dir=data/dagger600 environment.params.episodes=600 planner.params.weights=<model>
extends: dagger-rules.yaml
name: dagger-navigate
description: >
  On-policy rounds on SAPIEN train with the rules task decomposer; the search teacher (the heuristic
  with navigate) may walk to a mapped category, and those walks are labels.
data:
  onpolicy:
    explorer: {type: heuristic, params: {navigate: true}}
    label_navigate: true
